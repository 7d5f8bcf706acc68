"""The monitors' unit-circle table (cpp/edmd/unit_circle.hpp) against libm's sin and cos."""

from __future__ import annotations

import numpy as np

from granlmp.edmd import _core


def test_table_sin_cos_are_within_a_few_ulp_of_libm():
    """Both sides round their argument: the reference fl(2 pi) u by at most 2 (2 pi |u|) eps,
    the table's points fl(2 pi k/1024) (k/1024 < 1) by at most 2 (2 pi) eps; the products,
    the Taylor step (terms below 1e-19 dropped) and the results add a few eps (eps = 2^-53,
    the unit roundoff). Measured: 1.5e-15 for |u| <= 2, against the bound 5e-15; the sine
    series without its phi^5 term would miss by up to 7e-14."""
    u = np.concatenate([np.random.default_rng(7).uniform(-1.0, 2.0, 200_000),
                        np.arange(-1024, 2048) / 1024.0])   # the table's own points
    s, c = _core.sincos_turns(u)
    eps = 2.0 ** -53
    bound = 2.0 * (2.0 * np.pi) * (1.0 + np.abs(u).max()) * eps + 8 * eps
    assert np.abs(s - np.sin(2.0 * np.pi * u)).max() <= bound
    assert np.abs(c - np.cos(2.0 * np.pi * u)).max() <= bound
    assert s.shape == c.shape == u.shape
