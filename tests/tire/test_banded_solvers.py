"""The structure's banded solvers against dense ``numpy.linalg.solve``.

Reference: the dense matrix assembled from the same bands; tolerance 1e-12 on well-conditioned
systems (diagonally dominant, condition number below 10), i.e. a few hundred ulp of round-off.
"""
import numpy as np

from hsstm_mj.tire import structure_numba as sk

N, NB = 60, 5   # the LTX's segments and strips


def _cyclic_penta(d, e, g, s):
    A = np.diag(d[:, s]).astype(float)
    n = d.shape[0]
    for i in range(n):
        for off, band in ((1, e), (2, g)):
            A[i, (i + off) % n] += band[i, s]
            A[(i + off) % n, i] += band[i, s]
    return A


def test_penta_factor_solve_matches_dense_and_its_factors_solve_again():
    rng = np.random.default_rng(1)
    d = 4.0 + rng.random((N, NB))
    e = 0.5 * rng.normal(size=(N, NB))
    g = 0.3 * rng.normal(size=(N, NB))
    r = rng.normal(size=(N, NB))
    dense = np.stack([np.linalg.solve(_cyclic_penta(d, e, g, s), r[:, s]) for s in range(NB)], 1)
    fused = r.copy()
    F = np.empty((7, N, NB))
    sk.penta_factor_solve(d, e, g, F, fused)
    assert np.abs(fused - dense).max() < 1e-12
    # the factors it leaves behind solve other right-hand sides (penta_solve, the lateral
    # bending's constant factor), also when factorised with a zero right-hand side
    r2 = rng.normal(size=(N, NB))
    ref2 = np.stack([np.linalg.solve(_cyclic_penta(d, e, g, s), r2[:, s]) for s in range(NB)], 1)
    for rhs in (r.copy(), np.zeros((N, NB))):
        F = np.empty((7, N, NB))
        sk.penta_factor_solve(d, e, g, F, rhs)
        again = r2.copy()
        sk.penta_solve(F, again)
        assert np.abs(again - ref2).max() < 1e-12


def test_cyclic_solve_matches_dense_for_both_right_hand_sides():
    rng = np.random.default_rng(2)
    a = 3.0
    b = 0.6 * rng.normal(size=(N, NB))
    r1 = rng.normal(size=(N, NB))
    r2 = rng.normal(size=(N, NB))
    zero = np.zeros((N, NB))
    work = [np.empty((N, NB)) for _ in range(5)]
    q1, q2 = r1.copy(), r2.copy()
    sk.cyclic_solve(a, b, q1, q2, *work)
    for s in range(NB):
        A = _cyclic_penta(np.full((N, NB), a), b, zero, s)
        assert np.abs(q1[:, s] - np.linalg.solve(A, r1[:, s])).max() < 1e-12
        assert np.abs(q2[:, s] - np.linalg.solve(A, r2[:, s])).max() < 1e-12
