"""ISO 8608:2016 classification (docs/MODEL.md §1)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from roughtrac_ros.model import RoughtracError, iso8608
from roughtrac_ros.model.profile import random_profile
from roughtrac_ros.model.road_class import classify_profile


def test_class_means_and_limits_are_the_standards():
    assert [iso8608.CLASS_MEAN[c] * 1e6 for c in "ABCDEFGH"] == [16, 64, 256, 1024, 4096, 16384, 65536, 262144]
    assert iso8608.class_limits("A") == (0.0, 32e-6)
    assert iso8608.class_limits("B") == pytest.approx((32e-6, 128e-6))
    assert iso8608.class_limits("H")[0] == pytest.approx(131072e-6)
    assert iso8608.classify(31.9e-6) == "A" and iso8608.classify(32.1e-6) == "B"
    assert iso8608.classify(1e3) == "H"


@pytest.mark.parametrize("letter", list("ABCDEFGH"))
def test_generated_profiles_of_every_class_classify_back(letter):
    go = iso8608.go_of_class(letter)
    y = random_profile(800.0, 0.05, go, 2.0, seed=ord(letter))
    gd = classify_profile(y, 0.05).gd_n0
    assert iso8608.classify(gd) == letter
    assert gd == pytest.approx(iso8608.CLASS_MEAN[letter], rel=0.25)


def test_thesis_roads_fall_in_the_expected_classes():
    # Table 5.1 geometric means with n = 2, read at n0 = 0.1 c/m.
    assert iso8608.classify(iso8608.gd_of_power_law(2.5e-7, 2)) == "A"
    assert iso8608.classify(iso8608.gd_of_power_law(4.1e-6, 2)) == "C"
    assert iso8608.classify(iso8608.gd_of_power_law(6.5e-5, 2)) == "E"


@given(st.floats(1e-9, 10.0), st.floats(1.0001, 100.0))
def test_classification_is_monotone(gd, factor):
    order = "ABCDEFGH"
    assert order.index(iso8608.classify(gd * factor)) >= order.index(iso8608.classify(gd))


@pytest.mark.parametrize("bad", ["Z", "", "AB", "1"])
def test_unknown_class_named(bad):
    with pytest.raises(RoughtracError, match="class"):
        iso8608.check_class(bad)


def test_non_positive_gd_rejected():
    with pytest.raises(RoughtracError):
        iso8608.classify(0.0)
    with pytest.raises(RoughtracError):
        iso8608.classify(np.nan)
