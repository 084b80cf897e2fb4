"""Enveloping functions (ch. 3) and their experimental derivation (eq. 7.1)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from roughtrac_ros.model import Envelope, RoughtracError, Tyre
from roughtrac_ros.model.envelope import (
    exponential_gain,
    fit_exponential,
    measured_gain,
    rectangular_gain,
    table_7_3_constants,
)
from roughtrac_ros.model.profile import random_profile
from roughtrac_ros.model.simulate import moving_average


def test_rectangular_zero_at_contact_length_wavelength():
    d = float(Tyre().at(137.9e3).half_contact)
    assert rectangular_gain(0.0, d) == 1.0
    assert abs(rectangular_gain(1.0 / (2 * d), d)) < 1e-12  # sin(π) = 0
    assert rectangular_gain(0.25 / d, d) == pytest.approx(2 / np.pi)  # sin(π/2)/(π/2)


@given(st.floats(0.5, 20), st.floats(1.0, 3.0))
def test_exponential_is_half_at_a(a, b):
    assert exponential_gain(a, a, b) == pytest.approx(0.5)


def test_table_7_3_rows_and_interpolation():
    a, b = table_7_3_constants(np.array([34.5e3, 310.3e3, 10e3, 900e3]))
    np.testing.assert_allclose(a, [2.7, 6.8, 2.7, 6.8])
    np.testing.assert_allclose(b, [1.8, 1.6, 1.8, 1.6])
    mid_a, _ = table_7_3_constants(np.sqrt(34.5e3 * 310.3e3))
    assert float(mid_a) == pytest.approx((2.7 + 6.8) / 2)


def test_none_envelope_passes_everything():
    g = Envelope("none").gain(np.array([0.1, 1.0, 10.0]), 0.07, 137.9e3)
    np.testing.assert_array_equal(g, 1.0)


def test_unknown_envelope_named():
    with pytest.raises(RoughtracError, match="envelope"):
        Envelope("gaussian")


def test_measured_gain_of_moving_average_is_sinc():
    """A rolled-over profile (moving average over 2d) gives |H_E| = |sin 2πΩd / 2πΩd| by eq. 7.1."""
    dx, window = 0.004, 35
    y1 = random_profile(200.0, dx, 6e-6, 1.6, seed=5)
    y2, _ = moving_average(y1, window)
    omega, gain = measured_gain(y1[: y2.size], y2, dx, segment=4096)
    d = window * dx / 2
    sel = (omega > 0.2) & (omega < 0.6 / d)  # before the first zero of the sinc
    np.testing.assert_allclose(gain[sel], np.abs(rectangular_gain(omega[sel], d)), rtol=0.05, atol=0.01)


def test_fit_envelope_recovers_table_7_3_constants():
    """Filter a profile through a known exponential envelope, then fit it back (eq. 7.1, 3.6)."""
    dx = 0.0035
    y1 = random_profile(120.0, dx, 5e-5, 1.8, seed=11)
    spectrum = np.fft.rfft(y1)
    omega = np.fft.rfftfreq(y1.size, dx)
    y2 = np.fft.irfft(spectrum * exponential_gain(omega, 2.7, 1.8), n=y1.size)
    om, gain = measured_gain(y1, y2, dx, segment=2048)
    fit = fit_exponential(om, gain, (0.3, 8.0))
    assert fit.a == pytest.approx(2.7, rel=0.05)
    assert fit.b == pytest.approx(1.8, rel=0.05)


def test_fit_envelope_rejects_mismatched_profiles():
    with pytest.raises(RoughtracError, match="same length"):
        measured_gain(np.zeros(100), np.zeros(90), 0.01)
