"""Appendix F row by row: the thesis's measured columns against its own definitions.

Tolerances. η and η_n are printed to 3 decimals, so η_n/η carries ≤ 0.002 of rounding; three
tables (rough1 both pressures, rough2 at 34.5 kPa) also show a steady +0.006..0.008 offset, as if
η_n had been computed with a σ about 5 % below the printed one. We accept 0.01 on the ratio.
η from V = r_r·ω·(1 − s) is accepted within 1 %: the carriage speed is not a column and r_r is
known to about ±0.003 m. Rows outside either bound are listed by name in appendix_f.py, and
the tests fail if that list is wrong in either direction.
"""

import pytest

from appendix_f import INCONSISTENT_ETA, INCONSISTENT_IDENTITY, RIG_LOAD, runs
from roughtrac_ros.model.traction import efficiencies

RUNS = runs()


def test_all_forty_rows_are_there():
    assert len(RUNS) == 40
    assert {r.surface for r in RUNS} == {"flat", "rough1", "rough2", "sine"}


def _identity_error(run) -> float:
    return run.eta_n / run.eta - (1.0 - run.dbp_std / run.dbp)  # eqs. 4.35-4.36


def _eta_error(run) -> float:
    eta, _ = efficiencies(run.dbp, run.dbp_std, run.speed, run.torque, run.omega)
    return float(eta) / run.eta - 1.0


def _check_listed(run, error: float, listed: set[str]) -> None:
    """A listed row must miss the bound (or come off the list); every other row must meet it."""
    if run.row in listed:
        assert abs(error) > 0.01, f"{run.row} is consistent: take it off the list"
    else:
        assert abs(error) <= 0.01


@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.row)
def test_nominal_efficiency_identity_row_by_row(run):
    _check_listed(run, _identity_error(run), INCONSISTENT_IDENTITY)


@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.row)
def test_efficiency_from_rolling_radius_row_by_row(run):
    _check_listed(run, _eta_error(run), INCONSISTENT_ETA)


@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.row)
def test_pull_coefficient_and_eta_n_row_by_row(run):
    assert run.dbp / RIG_LOAD == pytest.approx(run.pull, abs=0.0011)
    if run.row not in INCONSISTENT_IDENTITY | INCONSISTENT_ETA:
        _, eta_n = efficiencies(run.dbp, run.dbp_std, run.speed, run.torque, run.omega)
        assert float(eta_n) == pytest.approx(run.eta_n, rel=0.02)


def test_implied_carriage_speed_is_the_texts():
    speeds = [r.speed for r in RUNS]
    assert 0.16 <= min(speeds) and max(speeds) <= 0.18  # "0.18 m/s"; rows imply 0.163-0.177
