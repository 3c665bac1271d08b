"""scoe_analysis.stats: Welch's test, the bootstrap, the p format."""
import math

import numpy as np
import pytest

from scoe_analysis import stats


def test_welch_matches_the_hand_computed_case():
    # a: mean 2.5, variance 5/3; b: mean 5, variance 20/3; n = 4 each.
    # se = sqrt(5/12 + 20/12) = sqrt(25/12), t = -2.5 / se = -sqrt(3);
    # Welch-Satterthwaite df = (25/12)^2 / ((5/12)^2/3 + (20/12)^2/3) = 4.41.
    t, p = stats.welch(np.array([1, 2, 3, 4.]), np.array([2, 4, 6, 8.]))
    assert t == pytest.approx(-math.sqrt(3), rel=1e-12)
    df = (25 / 12) ** 2 / ((5 / 12) ** 2 / 3 + (20 / 12) ** 2 / 3)
    assert df == pytest.approx(4.4118, abs=1e-4)
    assert p == pytest.approx(0.1516, abs=1e-4)  # t distribution, 4.41 df


def test_bootstrap_is_determined_by_its_seed():
    a, b = np.array([1., 4., 2., 8., 5.]), np.array([3., 3., 9., 1., 0.])
    first = stats.bootstrap_ci(a, b, np.random.default_rng(0), n=2000)
    again = stats.bootstrap_ci(a, b, np.random.default_rng(0), n=2000)
    other = stats.bootstrap_ci(a, b, np.random.default_rng(1), n=2000)
    assert first == again
    assert first != other
    assert first[0] < a.mean() - b.mean() < first[1]


def test_bootstrap_of_constant_samples_is_their_difference():
    lo, hi = stats.bootstrap_ci(np.full(3, 2.), np.full(4, 5.), np.random.default_rng(0), n=50)
    assert (lo, hi) == (-3., -3.)


def test_sd_is_the_sample_sd_and_nan_for_one_value():
    assert stats.sd([1., 3.]) == pytest.approx(math.sqrt(2))
    assert math.isnan(stats.sd([1.]))


@pytest.mark.parametrize("p, text", [(0.0264, "0.026"), (0.0005, "0.001"),
                                     (0.00049, "< 0.001"), (float("nan"), "nan")])
def test_format_p(p, text):
    assert stats.format_p(p) == text
