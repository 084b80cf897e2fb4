"""Cost of an η_n evaluation and of a slip × pressure sweep, vectorised vs a scalar Python loop.

Both sides are measured in this run on this machine; the ratio is what to read. Run with
``make bench`` (or ``python benchmarks/bench_model.py``).
"""

from __future__ import annotations

import math

import numpy as np
from timing import median_time

from roughtrac_ros.model import OperatingPoint, PowerLawRoad, predict

ROAD = PowerLawRoad(4e-6, 2.0)
PRESSURES = (310.3e3, 137.9e3, 34.5e3)
SLIPS = np.linspace(0.02, 0.65, 64)


def scalar_eta_n(pressure: float, slip: float, speed: float = 5.0, go: float = 4e-6, n: float = 2.0) -> float:
    """The same chain in plain Python floats over the same 200 bins (trapezoid rule)."""
    m, g, ro, h = 200.0, 9.81, 0.374, 0.17
    load = m * g
    k = 30000 + 0.773 * pressure
    q = (-4.61 * math.log10(pressure) + 26.82) * 1e-3
    zeta = -0.1363 * math.log10(pressure) + 0.7884
    wn = math.sqrt(k / m)
    fn, c = wn / (2 * math.pi), 2 * zeta * m * wn
    defl = load / k
    rr, xi, d = ro - defl, 1 - math.exp(-7 * defl / h), 0.5 * q * math.sqrt(load)
    torque = 330 * (1 - math.exp(-30 * slip)) + 20
    omega = speed / (rr * (1 - slip))
    j = (torque / (8 * ro**3) - xi * c * omega**2 / (12 * speed)) * q * q
    e2, e3 = j * c, j * k
    zz = var = 0.0
    bins = 200
    step = (20.0 - 0.1) / (bins - 1)
    for i in range(bins):
        f = 0.1 + i * step
        w = step * (0.5 if i in (0, bins - 1) else 1.0)
        x = 2 * math.pi * f * d / speed
        env = (math.sin(x) / x) ** 2
        r = f / fn
        hz = r**4 / ((1 - r * r) ** 2 + (2 * zeta * r) ** 2)
        sz = hz * env * go * speed ** (n - 1) * f ** (-n)
        zz += (2 * math.pi * f) ** 2 * sz * w
        var += (e3 * e3 + (2 * math.pi * f * e2) ** 2) * sz * w
    mean = torque / ro + j * load - xi * c * zz / speed
    return (mean - math.sqrt(var)) * speed / (torque * omega)




def main() -> None:
    # Same numbers first: the baseline is a real baseline only if it computes the same thing.
    ref = predict(ROAD, OperatingPoint(137.9e3, 5.0, 0.2)).eta_n
    assert abs(scalar_eta_n(137.9e3, 0.2) - ref) < 1e-9, "scalar baseline disagrees with the model"

    one_vec = median_time(lambda: predict(ROAD, OperatingPoint(137.9e3, 5.0, 0.2)), 300)
    one_loop = median_time(lambda: scalar_eta_n(137.9e3, 0.2), 300)
    grid = OperatingPoint(np.array(PRESSURES)[:, None], 5.0, SLIPS[None, :])
    sweep_vec = median_time(lambda: predict(ROAD, grid), 100)
    sweep_loop = median_time(lambda: [scalar_eta_n(p, float(s)) for p in PRESSURES for s in SLIPS], 10)
    print("roughtrac model benchmark (median of repeated runs, this machine, this run)")
    print(f"  one η_n evaluation, 200-bin band : vectorised {one_vec * 1e3:8.3f} ms | scalar loop {one_loop * 1e3:8.3f} ms | ratio {one_loop / one_vec:6.1f}×")
    print(f"  64 slips × 3 pressures sweep     : vectorised {sweep_vec * 1e3:8.3f} ms | scalar loop {sweep_loop * 1e3:8.3f} ms | ratio {sweep_loop / sweep_vec:6.1f}×")
    print(f"  aims: one evaluation < 1 ms ({'met' if one_vec < 1e-3 else 'MISSED'}), sweep < 5 ms ({'met' if sweep_vec < 5e-3 else 'MISSED'})")


if __name__ == "__main__":
    main()
