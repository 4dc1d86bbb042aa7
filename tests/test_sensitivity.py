"""The one mean ratio of two sensitivity curves: the mean of the per-mode ratios over the modes
both curves hold, not the ratio of their means."""

import numpy as np
import pytest

from lgswfs.estimation.sensitivity import mean_ratio


def test_mean_ratio_is_the_mean_of_per_mode_ratios():
    b = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    a = b * np.array([9.0, 9.0, 1.0, 2.0, 3.0])  # per-mode ratios; the first two left out
    assert mean_ratio(a, b, first=2) == pytest.approx(2.0, rel=1e-15)
    # the ratio of the means would weight the modes by b: (4 + 16 + 48) / 28 = 2.43
    assert a[2:].mean() / b[2:].mean() == pytest.approx(68 / 28)


def test_mean_ratio_uses_the_common_modes():
    assert mean_ratio(np.full(10, 3.0), np.ones(4), first=1) == pytest.approx(3.0)
