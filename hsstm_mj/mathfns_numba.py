"""Elementary functions for the numba kernels, compiled inline without a libm call.

A libm call inside a hot loop stops LLVM from vectorising it and makes it keep the loop's live
values across the call; these rational forms cost a few multiply-adds and a division instead.
Used where the argument range or the accuracy needed allows it (each function states its error).

Cephes atan (S. L. Moshier, Cephes Math Library 2.8): ``atan(z) = z + z^3 P(z^2) / Q(z^2)``.
"""
from __future__ import annotations

import math

from numba import njit

AT_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
        -1.228866684490136173410e2, -6.485021904942025371773e1)
AT_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
        4.853903996359136964868e2, 1.945506571482613964425e2)
AT_MOREBITS = 6.123233995736765886130e-17   # pi / 2 - fl(pi / 2)
TAN_PI_8 = 0.41421356237309504880


@njit(cache=True, error_model="numpy", inline="always")
def atan_rational(t):
    """``atan(t)`` by Cephes' rational form without range reduction: within 1 ulp of libm's
    ``atan`` for ``|t| <= 0.66`` (beyond, the error grows: reduce the argument first)."""
    z = t * t
    p = (((AT_P[0] * z + AT_P[1]) * z + AT_P[2]) * z + AT_P[3]) * z + AT_P[4]
    q = ((((z + AT_Q[0]) * z + AT_Q[1]) * z + AT_Q[2]) * z + AT_Q[3]) * z + AT_Q[4]
    return t + t * (z * p / q)


@njit(cache=True, error_model="numpy", inline="always")
def atan2_inline(y, x):
    """``atan2(y, x)`` in ``[-pi, pi]``: octant reduction to ``|z| <= tan(pi/8)`` and Cephes'
    rational ``atan``, branch-free (selects), so a loop over it vectorises (the rigid wheel's
    shear-bin pass: ~20 ns per node less than with ``math.atan2``); within 2 ulp of
    ``math.atan2`` (``tests/test_mathfns.py``, 2e6 random angles)."""
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    hi = ay if swap else ax
    lo = ax if swap else ay
    med = lo > TAN_PI_8 * hi
    num = lo - hi if med else lo
    den = lo + hi if med else hi
    z = num / den if den > 0.0 else 0.0
    zz = z * z
    pp = (((AT_P[0] * zz + AT_P[1]) * zz + AT_P[2]) * zz + AT_P[3]) * zz + AT_P[4]
    qq = ((((zz + AT_Q[0]) * zz + AT_Q[1]) * zz + AT_Q[2]) * zz + AT_Q[3]) * zz + AT_Q[4]
    r = z + z * zz * (pp / qq)
    if med:
        r = (0.25 * math.pi + 0.5 * AT_MOREBITS) + r
    if swap:
        r = (0.5 * math.pi + AT_MOREBITS) - r
    if x < 0.0:
        r = (math.pi + 2.0 * AT_MOREBITS) - r
    return -r if y < 0.0 else r
