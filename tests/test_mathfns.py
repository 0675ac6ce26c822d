"""The kernels' inline elementary functions against libm (``math.atan2``, ``math.atan``).

Tolerances are the functions' documented accuracy in ulp of the libm result: 2 ulp for the
octant-reduced ``atan2`` (two roundings more than libm: the reduction's division and the added
multiple of pi / 4), 1 ulp for the unreduced rational ``atan`` on ``|t| <= 0.66``.
"""
import math

import numpy as np
from numba import njit

from hsstm_mj.mathfns_numba import atan2_inline, atan_rational


@njit(cache=True)
def _atan2_all(y, x, out):
    for k in range(y.size):
        out[k] = atan2_inline(y[k], x[k])


@njit(cache=True)
def _atan_all(t, out):
    for k in range(t.size):
        out[k] = atan_rational(t[k])


def _ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.maximum(np.abs(ref), 1e-300))


def test_atan2_inline_within_two_ulp_on_every_quadrant():
    rng = np.random.default_rng(7)
    ang = rng.uniform(-math.pi, math.pi, 2_000_000)
    r = 10.0 ** rng.uniform(-6, 6, ang.size)
    y, x = r * np.sin(ang), r * np.cos(ang)
    # the axes, the diagonals and the octant boundaries tan(pi/8) exactly
    t8 = math.tan(math.pi / 8)
    extra = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [1.0, 1.0], [-1.0, -1.0],
                      [t8, 1.0], [1.0, t8], [-t8, -1.0], [0.0, 0.0]])
    y = np.concatenate([y, extra[:, 0]])
    x = np.concatenate([x, extra[:, 1]])
    out = np.empty_like(y)
    _atan2_all(y, x, out)
    ref = np.array([math.atan2(a, b) for a, b in zip(y, x)])
    assert _ulps(out, ref).max() <= 2.0
    assert out[-1] == 0.0


def test_atan_rational_within_one_ulp_up_to_0_66():
    t = np.concatenate([np.linspace(-0.66, 0.66, 1_000_001), [1e-300, -1e-12, 0.0]])
    out = np.empty_like(t)
    _atan_all(t, out)
    assert _ulps(out, np.arctan(t)).max() <= 1.0
