"""Write the example tyre-test files of this folder: the thesis's 7:00 R16 XCL (eqs. 6.2-6.4,
Table 7.3) measured as a lab would, with a fixed seed, so `roughtrac tyre fit` has something to
fit (README.md there). Run from anywhere: python config/tyres/examples/make_examples.py

Noise, of the order of the instruments of such tests: deflection σ 0.2 mm (dial gauge), load
σ 0.5 % (load cell), footprint length σ 2 mm (an ink print read with a rule), drop-test
displacement σ 0.1 mm on a 20 mm release (a displacement transducer), sampled at 500 Hz for
2.5 s; the drop itself is integrated in time (m z'' + c z' + k z = 0), not written from its
closed form.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from roughtrac_ros.model.envelope import TABLE_7_3
from roughtrac_ros.model.tyre import Tyre

HERE = Path(__file__).resolve().parent
PRESSURES = (34.5e3, 69.0e3, 103.4e3, 137.9e3, 206.8e3, 275.8e3, 310.3e3)  # 5 to 45 psi
DROP_PRESSURES = (34.5e3, 69.0e3, 137.9e3, 206.8e3, 310.3e3)
DROP_MASS = 200.0  # kg on the tyre in the drop rig
SEED = 6


def generate(seed: int = SEED) -> dict[str, str]:
    """The four files' texts, from the thesis's tyre and the random stream ``seed``."""
    rng = np.random.default_rng(seed)
    tyre = Tyre()
    out = {}
    rows = ["pressure_pa,load_n,deflection_m"]
    for p in PRESSURES:
        k = float(tyre.stiffness_law(p))
        for load in np.arange(400.0, 3201.0, 400.0):
            measured = load * (1.0 + rng.normal(0.0, 0.005))
            rows.append(f"{p:.0f},{measured:.1f},{load / k + rng.normal(0.0, 2e-4):.5f}")
    out["load_deflection.csv"] = "\n".join(rows) + "\n"
    rows = ["pressure_pa,load_n,length_m"]
    for p in PRESSURES:
        q = float(tyre.contact_law(p))
        for load in np.arange(800.0, 3201.0, 600.0):
            measured = load * (1.0 + rng.normal(0.0, 0.005))
            rows.append(f"{p:.0f},{measured:.1f},{q * np.sqrt(load) + rng.normal(0.0, 2e-3):.4f}")
    out["footprint.csv"] = "\n".join(rows) + "\n"
    rows = ["pressure_pa,time_s,displacement_m"]
    t = np.arange(0.0, 2.5, 1.0 / 500.0)
    for p in DROP_PRESSURES:
        k = float(tyre.stiffness_law(p))
        zeta = float(tyre.damping_law(p))
        c = 2.0 * zeta * np.sqrt(k * DROP_MASS)
        sol = solve_ivp(lambda _t, y, c=c, k=k: [y[1], -(c * y[1] + k * y[0]) / DROP_MASS], (0.0, t[-1]), [0.02, 0.0], t_eval=t,
                        rtol=1e-10, atol=1e-13)
        rest = 0.150  # the transducer's reading at rest, m
        for ti, zi in zip(t, sol.y[0] + rest + rng.normal(0.0, 1e-4, t.size)):
            rows.append(f"{p:.0f},{ti:.3f},{zi:.5f}")
    out["drop.csv"] = "\n".join(rows) + "\n"
    out["envelope.csv"] = "\n".join(["pressure_pa,a,b"] + [f"{p:.0f},{a:g},{b:g}" for p, a, b in TABLE_7_3]) + "\n"
    return out


def main() -> None:
    for name, text in generate().items():
        (HERE / name).write_text(text)


if __name__ == "__main__":
    main()
