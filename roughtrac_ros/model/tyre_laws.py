"""A tyre property as a function of the inflation pressure P [Pa] (thesis §6.3, eqs. 6.2-6.4).

Three forms: the thesis's linear law (k_T = a + b·P, eq. 6.2), its log law (q = c·log10 P + d,
ζ = e·log10 P + f, eqs. 6.3-6.4) and a table against pressure, interpolated linearly in log P
and, outside its pressures, held at the end value or refused. All are frozen (a Tyre is hashed
by the memo of its states) and evaluate scalars or arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .errors import Numeric, RoughtracError

OUTSIDE = ("hold", "refuse")


@dataclass(frozen=True)
class LinearLaw:
    """y = a + b·P (eq. 6.2's form)."""

    a: float
    b: float

    def __call__(self, pressure: Numeric) -> np.ndarray:
        """The property at ``pressure`` [Pa]."""
        return self.a + self.b * np.asarray(pressure, dtype=float)

    def as_dict(self, names: tuple[str, str]) -> dict[str, Any]:
        """The file's mapping, with the coefficients under ``names``."""
        return {names[0]: self.a, names[1]: self.b}


@dataclass(frozen=True)
class LogLaw:
    """y = slope·log10(P) + intercept (eqs. 6.3-6.4's form, P in Pa)."""

    slope: float
    intercept: float

    def __call__(self, pressure: Numeric) -> np.ndarray:
        """The property at ``pressure`` [Pa]."""
        return cast("np.ndarray", self.slope * np.log10(np.asarray(pressure, dtype=float)) + self.intercept)

    def as_dict(self, names: tuple[str, str]) -> dict[str, Any]:
        """The file's mapping, with the coefficients under ``names``."""
        return {names[0]: self.slope, names[1]: self.intercept}


@dataclass(frozen=True)
class TableLaw:
    """A table (P_i, y_i), P strictly increasing, linear in log P between its rows; outside them
    ``outside`` = "hold" keeps the end value, "refuse" raises."""

    pressures: tuple[float, ...]
    values: tuple[float, ...]
    outside: str = "refuse"
    name: str = "property"

    def __post_init__(self) -> None:
        p = np.asarray(self.pressures, dtype=float)
        if p.size < 2 or p.size != len(self.values):
            raise RoughtracError(f"{self.name}: a table needs two or more pressures, one value each")
        if not np.all(np.isfinite(p)) or np.any(p <= 0.0) or np.any(np.diff(p) <= 0.0):
            raise RoughtracError(f"{self.name}: table pressures must be positive and strictly increasing")
        if not np.all(np.isfinite(np.asarray(self.values, dtype=float))):
            raise RoughtracError(f"{self.name}: table values must be finite numbers")
        if self.outside not in OUTSIDE:
            raise RoughtracError(f"{self.name}: outside must be one of {', '.join(OUTSIDE)}, got {self.outside!r}")

    def __call__(self, pressure: Numeric) -> np.ndarray:
        """The property at ``pressure`` [Pa]."""
        p = np.asarray(pressure, dtype=float)
        low, high = self.pressures[0], self.pressures[-1]
        if self.outside == "refuse" and (np.any(p < low * (1 - 1e-12)) or np.any(p > high * (1 + 1e-12))):
            bad = float(np.min(p)) if np.any(p < low) else float(np.max(p))
            raise RoughtracError(f"inflation pressure {bad / 1e3:g} kPa is outside the {self.name} table "
                                 f"({low / 1e3:g}-{high / 1e3:g} kPa), which the tyre file does not extend (outside: refuse)")
        return cast("np.ndarray", np.interp(np.log(p), np.log(self.pressures), self.values))

    def as_dict(self, names: tuple[str, str]) -> dict[str, Any]:
        """The file's mapping."""
        return {"pressure": list(self.pressures), "value": list(self.values), "outside": self.outside}


Law = LinearLaw | LogLaw | TableLaw


def check_positive(law: Law, pressure_range: tuple[float, float], name: str, limit: str | None = None) -> None:
    """Raise unless ``law`` is finite and positive over ``pressure_range`` [Pa] (its ends and
    200 log-spaced points between: the forms are monotonic or piecewise linear in log P), and
    within ``limit`` of model.limits (the bounds of the value's own parameter) if given."""
    low, high = pressure_range
    grid = np.geomspace(low, high, 200)
    if isinstance(law, TableLaw):
        inside = [p for p in law.pressures if low <= p <= high]
        grid = np.unique(np.concatenate([grid, inside]))
        if law.outside == "refuse" and (low < law.pressures[0] * (1 - 1e-12) or high > law.pressures[-1] * (1 + 1e-12)):
            raise RoughtracError(f"{name}: the table spans {law.pressures[0] / 1e3:g}-{law.pressures[-1] / 1e3:g} kPa, "
                                 f"less than the pressure_range {low / 1e3:g}-{high / 1e3:g} kPa (and outside: refuse)")
    values = law(grid)
    bad = ~np.isfinite(values) | (values <= 0.0)
    if np.any(bad):
        p = float(grid[np.argmax(bad)])
        raise RoughtracError(f"{name}: the law gives {float(values[np.argmax(bad)]):.4g} at {p / 1e3:.4g} kPa, inside the "
                             f"pressure_range {low / 1e3:g}-{high / 1e3:g} kPa (it must stay positive there)")
    if limit is not None:
        from .limits import LIMITS

        high_bad = values > LIMITS[limit].high
        if np.any(high_bad):
            p = float(grid[np.argmax(high_bad)])
            raise RoughtracError(f"{name}: the law gives {float(values[np.argmax(high_bad)]):.4g} at {p / 1e3:.4g} kPa, inside "
                                 f"the pressure_range {low / 1e3:g}-{high / 1e3:g} kPa, where {limit} must be in "
                                 f"{LIMITS[limit].describe()}")
