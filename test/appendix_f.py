"""Appendix F traction runs, loaded from test/data/appendix_f.csv."""

import csv
from dataclasses import dataclass
from pathlib import Path

DATA = Path(__file__).parent / "data" / "appendix_f.csv"
RIG_LOAD = 1640.0  # N, static load of the rig (ch. 6)
# Loaded rolling radius of the rig tyre (the thesis, ch. 6): about 0.364 m at 310.3 kPa, 0.344 m at 34.5 kPa.
ROLLING_RADIUS = {310.3: 0.364, 34.5: 0.344}


@dataclass(frozen=True)
class Run:
    row: str
    surface: str
    pressure_kpa: float
    omega: float
    slip: float
    torque: float
    dbp: float
    dbp_std: float
    pull: float
    eta: float
    eta_n: float

    @property
    def speed(self) -> float:
        """Carriage speed implied by V = r_r·ω·(1 − s) (eq. 4.6) [m/s]."""
        return ROLLING_RADIUS[self.pressure_kpa] * self.omega * (1.0 - self.slip)


def runs() -> list[Run]:
    with DATA.open() as handle:
        lines = [line for line in handle if not line.startswith("#")]
    return [
        Run(
            row=r["row"], surface=r["surface"], pressure_kpa=float(r["pressure_kpa"]), omega=float(r["omega"]),
            slip=float(r["slip_pct"]) / 100.0, torque=float(r["torque"]), dbp=float(r["dbp"]),
            dbp_std=float(r["dbp_std"]), pull=float(r["pull"]), eta=float(r["eta"]), eta_n=float(r["eta_n"]),
        )
        for r in csv.DictReader(lines)
    ]


# Rows whose printed columns disagree with each other beyond rounding (see test_appendix_f.py).
INCONSISTENT_IDENTITY = {"rough1-310-4", "rough2-310-3", "rough2-310-4", "rough2-310-5", "sine-310-3", "sine-34-2", "sine-34-4"}
INCONSISTENT_ETA = {"flat-310-2", "rough2-310-5"}
