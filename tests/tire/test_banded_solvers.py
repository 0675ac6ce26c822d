"""The structure's banded solvers against dense ``numpy.linalg.solve``.

Reference: the dense matrix assembled from the same bands; tolerance 1e-12 on well-conditioned
systems (diagonally dominant, condition number below 10), i.e. a few hundred ulp of round-off.
The solvers work on the row planes (``imp[IMP_ROW]``), strip ``s`` of an ``(n_seg, n_elm)``
plane being system ``s``.
"""
import numpy as np
import pytest

from hsstm_mj.tire import structure_numba as sk

N = 60   # the LTX's segments


def _cyclic_penta(d, e, g, s):
    A = np.diag(d[:, s]).astype(float)
    n = d.shape[0]
    for i in range(n):
        for off, band in ((1, e), (2, g)):
            A[i, (i + off) % n] += band[i, s]
            A[(i + off) % n, i] += band[i, s]
    return A


def _plane(W, p, nb):
    return sk._plane_view(W, p, N, nb)


def _penta_bands(rng, nb, diag=4.0):
    return (diag + rng.random((N, nb)), 0.5 * rng.normal(size=(N, nb)),
            0.3 * rng.normal(size=(N, nb)))


def _factorised(d, e, g, r):
    W = sk.row_planes()
    for p, band in ((sk.P_BD, d), (sk.P_BE, e), (sk.P_BG, g), (sk.P_BRHS, r)):
        _plane(W, p, d.shape[1])[:] = band
    sk.penta_factor_solve(W, N, d.shape[1])
    return W


def test_penta_factor_solve_matches_dense():
    rng = np.random.default_rng(1)
    nb = 5
    d, e, g = _penta_bands(rng, nb)
    r = rng.normal(size=(N, nb))
    dense = np.stack([np.linalg.solve(_cyclic_penta(d, e, g, s), r[:, s]) for s in range(nb)], 1)
    W = _factorised(d, e, g, r)
    assert np.abs(_plane(W, sk.P_BRHS, nb) - dense).max() < 1e-12


@pytest.mark.parametrize("nb", [1, 4, 5])   # strips in pairs, and the odd one alone
def test_strip_solves_match_dense_for_all_three_systems(nb):
    rng = np.random.default_rng(2 + nb)
    # bending: a new matrix, factorised as solved; lateral: the factors of penta_factor_solve
    # (factorised with a zero right-hand side, as lateral_factor does)
    d, e, g = _penta_bands(rng, nb)
    dl, el, gl = _penta_bands(rng, nb, diag=5.0)
    LT = _factorised(dl, el, gl, np.zeros((N, nb)))
    a = 3.0
    b = 0.6 * rng.normal(size=(N, nb))
    rb, rl, r1, r2 = (rng.normal(size=(N, nb)) for _ in range(4))
    RW = sk.row_planes()
    C = np.zeros(sk.IMP_PLANES[sk.IMP_CHORD] * sk.IMP_PLANE)
    for p, val in ((sk.P_BD, d), (sk.P_BE, e), (sk.P_BG, g), (sk.P_BRHS, rb), (sk.P_LRR, rl),
                   (sk.P_AOFF, b), (sk.P_MU, r2)):
        _plane(RW, p, nb)[:] = val
    _plane(C, sk.P_ARHS, nb)[:] = r1
    sk.strip_solves(RW, C, LT, a, N, nb)
    zero = np.zeros((N, nb))
    for s in range(nb):
        A_b = _cyclic_penta(d, e, g, s)
        A_l = _cyclic_penta(dl, el, gl, s)
        A_c = _cyclic_penta(np.full((N, nb), a), b, zero, s)
        for got, A, rhs in ((_plane(RW, sk.P_BRHS, nb), A_b, rb), (_plane(RW, sk.P_LRR, nb), A_l, rl),
                            (_plane(C, sk.P_ARHS, nb), A_c, r1), (_plane(RW, sk.P_MU, nb), A_c, r2)):
            assert np.abs(got[:, s] - np.linalg.solve(A, rhs[:, s])).max() < 1e-12
