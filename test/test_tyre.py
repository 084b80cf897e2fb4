"""Tyre laws of ch. 6 (eqs. 6.2-6.4) and derived properties."""

import math

import numpy as np
import pytest

from roughtrac_ros.model import RoughtracError, Tyre


def test_laws_at_310_kpa_by_hand():
    s = Tyre().at(310.3e3)
    assert float(s.stiffness) == pytest.approx(30000 + 0.773 * 310.3e3)
    q = (-4.61 * math.log10(310.3e3) + 26.82) * 1e-3
    assert float(s.contact_coefficient) == pytest.approx(q)
    assert float(s.damping_ratio) == pytest.approx(-0.1363 * math.log10(310.3e3) + 0.7884)
    k = 30000 + 0.773 * 310.3e3
    assert float(s.natural_frequency) == pytest.approx(math.sqrt(k / 200) / (2 * math.pi))
    # Chapter 6 quotes "5.6 Hz" for this pressure; the fitted law gives 5.85 Hz (4 % apart).
    assert float(s.natural_frequency) == pytest.approx(5.6, rel=0.05)
    assert float(s.rolling_radius) == pytest.approx(0.374 - 200 * 9.81 / k)
    assert float(s.half_contact) == pytest.approx(0.5 * q * math.sqrt(200 * 9.81))


def test_softer_tyre_is_more_flexible_longer_and_more_damped():
    s = Tyre().at(np.array([34.5e3, 137.9e3, 310.3e3]))
    assert np.all(np.diff(s.stiffness) > 0)
    assert np.all(np.diff(s.half_contact) < 0)
    assert np.all(np.diff(s.damping_ratio) < 0)
    assert np.all(np.diff(s.recovery) < 0)  # more deflection, more hysteresis (xi)


def test_overrides_replace_the_laws():
    s = Tyre(stiffness=2e5, damping_ratio=0.1, contact_coefficient=3e-3, mass=500).at(200e3)
    assert float(s.stiffness) == 2e5
    assert float(s.damping_ratio) == 0.1
    assert float(s.damping) == pytest.approx(2 * 0.1 * 500 * math.sqrt(2e5 / 500))


@pytest.mark.parametrize("pressure", [0.0, -1.0, float("nan"), 700e3])
def test_bad_pressures_are_named(pressure):
    with pytest.raises(RoughtracError, match="pressure"):
        Tyre().at(pressure)


def test_flat_tyre_is_rejected():
    with pytest.raises(RoughtracError, match="deflection"):
        Tyre(mass=5000).at(34.5e3)


def test_bad_tyre_fields_are_named():
    with pytest.raises(RoughtracError, match="tyre mass"):
        Tyre(mass=0)
