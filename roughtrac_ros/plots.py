"""Matplotlib figures for the CLI (headless: the Agg backend, PNG files)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .model.iso8608 import CLASSES, N0, WAVINESS, class_limits
from .model.sweep import AXIS, Curve


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# Written into every figure, so that --overwrite can tell our earlier output from a user's file.
METADATA = {"png": {"Software": "roughtrac"}, "pdf": {"Creator": "roughtrac"}, "svg": {"Creator": "roughtrac"}}


def save(fig: Any, path: Path, fmt: str = "png") -> None:
    """Save ``fig`` as ``fmt`` with roughtrac named in its metadata."""
    fig.savefig(path, format=fmt, metadata=METADATA[fmt])


def sweep_figure(kind: str, curves: list[Curve], path: Path, title: str) -> None:
    """η_n against the swept quantity, one line per curve, interior optima marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=110)
    name, unit, _ = AXIS[kind]
    scale = 100.0 if kind == "slip" else (1e-3 if kind == "pressure" else 1.0)
    for curve in curves:
        (line,) = ax.plot(curve.x * scale, curve.eta_n, label=curve.label)
        best = curve.optimum
        if best is not None:
            ax.plot(best[0] * scale, best[1], "o", color=line.get_color())
            ax.annotate(f"{best[0] * scale:.3g}", (best[0] * scale, best[1]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    if kind == "roughness":
        ax.set_xscale("log")
    shown_unit = {"slip": "%", "pressure": "kPa"}.get(kind, unit)
    ax.set_xlabel(f"{name} [{shown_unit}]")
    ax.set_ylabel("nominal tractive efficiency η_n")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def psd_figure(omega: np.ndarray, psd: np.ndarray, fit_line: tuple[np.ndarray, np.ndarray] | None, path: Path, title: str,
               fmt: str = "png") -> None:
    """A spatial PSD on log-log axes over the ISO 8608 class bands."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 5.0), dpi=110)
    keep = omega > 0
    lo, hi = omega[keep][0], omega[keep][-1]
    span = np.logspace(np.log10(min(lo, N0 / 2)), np.log10(hi), 100)
    shade = ("#f3f3f3", "#e4e4e4")
    for i, letter in enumerate(CLASSES):
        low, high = class_limits(letter)
        low = max(low, 1e-9)
        high = high if np.isfinite(high) else low * 8.0
        lines = [g * (span / N0) ** (-WAVINESS) for g in (low, high)]
        ax.fill_between(span, lines[0], lines[1], color=shade[i % 2], zorder=0)
        ax.text(span[-1], np.sqrt(lines[0][-1] * lines[1][-1]), f" {letter}", va="center", fontsize=8)
    ax.loglog(omega[keep], psd[keep], lw=1, label="Welch PSD")
    if fit_line is not None:
        ax.loglog(*fit_line, "--", lw=1.5, label="fit Go·Ω^-n")
    ax.set_xlabel("spatial frequency Ω [c/m]")
    ax.set_ylabel("PSD [m³]")
    ax.set_title(title, fontsize=10)
    ax.set_ylim(max(np.min(psd[keep][psd[keep] > 0]) / 10, 1e-14), np.max(psd[keep]) * 10)
    ax.grid(True, which="both", alpha=0.2)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path, fmt)
    plt.close(fig)
