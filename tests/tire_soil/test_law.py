"""The soil contact law of the HSSTM tread tips on flat punches of tips (closed forms).

Independent references: Bekker's pressure (12)/(150) and the unloading / reloading line
(157)/(158) evaluated by hand from the soil file's numbers, Janosi-Hanamoto (165) with Mohr-Coulomb
(167), the passive-earth bulldozing force (11)/(25)-(26), the bound on the rasterisation error of a
rectangle on a grid, and the NumPy reference of the kernel (written independently).
"""
import math

import numpy as np
import pytest

from hsstm_mj.errors import InputError
from hsstm_mj.soil import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import soil_contact_reference as ref
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.soil_contact import SoilTire, pack_footprint
from hsstm_mj.tire.ground_shapes import GROUND_GRID, GroundShape, ground_query_points

from .support import call_law, flat_lpar, flat_tips

SAND = load_soil("loose_sand_t10")          # n 0.8, k_c 16.54 kN/m^1.8, k_phi 911.4 kN/m^2.8
#: the same sand without the k_c / b term: its pressure does not depend on the patch width the law
#: measures between calls, so multi-call closed forms need no b bookkeeping
SAND0 = SAND.replace(k_c=0.0)
DT = 1e-3


def _terrain(spacing, soil=SAND, x0=-0.5, y0=-0.5):
    t = TerrainGrid(GridSpec(x0, y0, 1.0, 1.0, spacing), soil)
    t.ensure_region(-0.5, 0.5, -0.5, 0.5)
    return t


def _bekker(soil, z, b):
    return (soil.k_c / b + soil.k_phi) * z ** soil.n


# punch: 8 x 4 tips of 23.7 mm x 26.3 mm (0.19 m x 0.105 m, no multiple of any spacing), off the
# grid lines
NC, NL, LT, LL = 8, 4, 0.0237, 0.0263
CX, CY = 0.01234, -0.00771


@pytest.mark.parametrize("spacing", [0.04, 0.02, 0.01, 0.005, 0.0025])
def test_flat_punch_force_is_pressure_times_area_on_any_grid(spacing):
    """A punch aligned with the grid: the cells' covered fractions add up to the punch area exactly
    (the cells tile the plane), so the vertical force is ``p(z) A`` to rounding on every grid, the
    4 cm one coarser than the 2.4 cm tips included (no cell left out, none counted twice). The grid's
    pressure field (covered fraction x p on the edge cells) integrates to the same force."""
    t = _terrain(spacing)
    depth = 0.03
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -depth)
    lp = flat_lpar(NC, NL, LT, LL, SAND)
    out = call_law(t, tips, rows, np.zeros((len(tips), sc.N_STATE)), lp, DT)
    p = _bekker(SAND, depth, NL * LL)
    fz = out[:, 2].sum()
    assert fz == pytest.approx(p * NC * LT * NL * LL, rel=1e-12)
    assert np.allclose(out[:, 0:2], 0.0, atol=1e-9)
    _, _, pf = t.sample("p", -0.5, 0.5, -0.5, 0.5)
    assert pf.max() == pytest.approx(p, rel=1e-12)
    assert pf.sum() * spacing ** 2 == pytest.approx(fz, rel=1e-12)
    assert lp[sc.D_FZ_GRID] == pytest.approx(fz, rel=1e-12)
    assert lp[sc.D_AREA] == pytest.approx(NC * LT * NL * LL, rel=1e-12)


def test_turned_punch_converges_at_second_order_under_grid_refinement():
    """A punch turned 30 deg against the grid (the cell is mapped into the tips' frame as a box, an
    approximation at the footprint boundaries): over 40 random placements the rms of the relative
    force error against p x A falls by at least 3x per halving of the spacing (second order: about
    4 %, 1.1 %, 0.27 %, 0.07 % from 4 cm to 5 mm) and is below 0.5 % from 1 cm on."""
    rng = np.random.default_rng(1)
    offsets = rng.uniform(-0.02, 0.02, size=(40, 2))
    rms = []
    for spacing in (0.04, 0.02, 0.01, 0.005):
        errs = []
        for ox, oy in offsets:
            t = _terrain(spacing)
            tips, rows = flat_tips(NC, NL, LT, LL, CX + ox, CY + oy, -0.03, yaw=math.radians(30))
            out = call_law(t, tips, rows, np.zeros((len(tips), sc.N_STATE)),
                           flat_lpar(NC, NL, LT, LL, SAND), DT)
            errs.append(out[:, 2].sum() / (_bekker(SAND, 0.03, NL * LL) * NC * LT * NL * LL) - 1.0)
        rms.append(float(np.sqrt(np.mean(np.square(errs)))))
    assert all(b < a / 3.0 for a, b in zip(rms, rms[1:])), rms
    assert rms[2] < 0.005


def test_unloading_reloading_line_and_rut():
    """Load to z1, lift to z2 < z1, press to z3 (z2 < z3 < z1): both follow the line
    ``p_u - k_u (z_u - z)`` with ``k_u = k_0 + A_u z_u`` (157)/(158); past z1 the virgin curve
    again; lifting off leaves the rut ``z_u - p_u / k_u`` (the plastic sinkage)."""
    s = 0.005
    t = _terrain(s, SAND0)
    lp = flat_lpar(NC, NL, LT, LL, SAND0)
    state = np.zeros((NC * NL, sc.N_STATE))
    b = NL * LL
    z1, z2, z3, z4 = 0.05, 0.04, 0.045, 0.06
    pu = _bekker(SAND0, z1, b)
    ku = SAND0.k_0 + SAND0.a_u * z1
    assert ku * z1 > pu          # the secant floor of the law is inactive for this state
    forces = {}
    for z in (z1, z2, z3, z4):
        tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -z)
        out = call_law(t, tips, rows, state, lp, DT)
        forces[z] = out[:, 2].sum() / (lp[sc.D_AREA])
    n_loaded = lp[sc.D_NODES]
    assert forces[z1] == pytest.approx(pu, rel=1e-12)
    assert forces[z2] == pytest.approx(pu - ku * (z1 - z2), rel=1e-10)
    assert forces[z3] == pytest.approx(pu - ku * (z1 - z3), rel=1e-10)
    assert forces[z4] == pytest.approx(_bekker(SAND0, z4, b), rel=1e-12)
    # lift off: the punch is far above, the nodes it left rebound to the rut of the last load
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, 0.2)
    call_law(t, tips, rows, state, lp, DT)
    pu4, ku4 = _bekker(SAND0, z4, b), SAND0.k_0 + SAND0.a_u * z4
    _, _, sink = t.sinkage_map(-0.5, 0.5, -0.5, 0.5)
    _, _, pf = t.sample("p", -0.5, 0.5, -0.5, 0.5)
    assert np.all(pf == 0.0)
    rut = sink[sink > 0]
    assert rut.size == n_loaded
    np.testing.assert_allclose(rut, z4 - pu4 / ku4, rtol=1e-12)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0, 200.0])
def test_shear_direction_and_janosi_magnitude_for_a_prescribed_slip(angle_deg):
    """Tips sliding at constant velocity over the soil at constant sinkage: after time T the shear
    displacement is ``j = |v| T`` along the slip, the shear force opposes it, and its ratio to the
    normal force is ``(c/p + tan phi)(1 - exp(-j/K))`` (165)/(167) exactly (every loaded node has the
    same pressure). Longitudinal, combined and lateral slip."""
    s = 0.005
    t = _terrain(s, SAND0)
    lp = flat_lpar(NC, NL, LT, LL, SAND0)
    state = np.zeros((NC * NL, sc.N_STATE))
    a = math.radians(angle_deg)
    v = 0.05 * np.array([math.cos(a), math.sin(a), 0.0])
    depth = 0.03
    p = _bekker(SAND0, depth, NL * LL)
    for k in range(12):
        c = np.array([CX, CY]) + v[:2] * k * DT
        tips, rows = flat_tips(NC, NL, LT, LL, c[0], c[1], -depth, velocity=v)
        out = call_law(t, tips, rows, state, lp, DT)
    j = 12 * DT * np.linalg.norm(v)
    np.testing.assert_allclose(np.hypot(state[:, 0], state[:, 1]), j, rtol=1e-12)
    ft = out[:, 0:2].sum(axis=0)
    fn = out[:, 2].sum()
    ratio = (SAND.c / p + math.tan(SAND.phi)) * (1.0 - math.exp(-j / SAND.k_shear))
    assert np.linalg.norm(ft) / fn == pytest.approx(ratio, rel=1e-10)
    np.testing.assert_allclose(ft / np.linalg.norm(ft), -v[:2] / np.linalg.norm(v), atol=1e-12)


def test_shear_displacement_follows_the_tips_motion_not_the_velocity_column():
    """SPEC (163)-(164): ``j`` integrates the contact point's slip velocity, i.e. its motion. The
    structure's tip velocity is a mid-substep value that can differ from the motion by O(h F / m)
    (docs/hsstm_soil.md); the law uses it only for a tip's first step (no previous position). Tips
    moved by ``v dt`` per call but handed ``2 v`` (or zero) as velocity: ``j = |v| (n - 1) dt`` plus
    the first step's ``|u| dt`` with ``u`` the velocity handed."""
    t = _terrain(0.005, SAND0)
    lp = flat_lpar(NC, NL, LT, LL, SAND0)
    v = np.array([0.05, 0.02, 0.0])
    for handed in (2.0 * v, 0.0 * v):
        state = np.zeros((NC * NL, sc.N_STATE))
        for k in range(10):
            c = np.array([CX, CY]) + v[:2] * k * DT
            tips, rows = flat_tips(NC, NL, LT, LL, c[0], c[1], -0.03, velocity=handed)
            call_law(t, tips, rows, state, lp, DT)
        j = 9 * DT * np.linalg.norm(v) + DT * np.linalg.norm(handed)
        np.testing.assert_allclose(np.hypot(state[:, sc.S_JT], state[:, sc.S_JL]), j, rtol=1e-12)


def test_shear_resets_when_a_tip_leaves_the_soil():
    """``j`` counts from the moment a tip entered contact: lifted clear it returns to zero."""
    t = _terrain(0.01)
    lp = flat_lpar(NC, NL, LT, LL, SAND)
    state = np.zeros((NC * NL, sc.N_STATE))
    v = (0.05, 0.0, 0.0)
    for z in (-0.02, -0.02, 0.05):
        tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, z, velocity=v)
        call_law(t, tips, rows, state, lp, DT)
    assert np.all(state[:, [sc.S_JT, sc.S_JL]] == 0.0)


def test_bulldozing_magnitude_direction_and_sidewall_share():
    """Rim moving at 1 m/s at 30 deg from the heading, tips not slipping (no shear): the horizontal
    soil force is ``b f(z)`` (11)/(25)-(26) against the rim's motion, ``b`` the loaded width and
    ``z`` the depth below the surface ahead; its lateral part goes to the tread edge facing the
    lateral motion (the sidewall), its longitudinal part to the whole flat punch (no front arc)."""
    s = 0.005
    t = _terrain(s)
    lp = flat_lpar(NC, NL, LT, LL, SAND, bulldozing=True)
    lp[sc.P_HAVE_RIM] = 1.0
    a = math.radians(30.0)
    lp[sc.P_VC:sc.P_VC + 3] = (math.cos(a), math.sin(a), 0.0)
    depth = 0.04
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -depth)
    out = call_law(t, tips, rows, np.zeros((NC * NL, sc.N_STATE)), lp, DT)
    width = lp[sc.D_WIDTH]
    assert width == pytest.approx(NL * LL, abs=s)
    n_phi = math.tan(math.pi / 4 + SAND.phi / 2) ** 2
    f_expected = width * (0.5 * SAND.gamma * depth ** 2 * n_phi
                          + 2 * SAND.c * depth * math.sqrt(n_phi))
    fh = out[:, 0:2].sum(axis=0)
    assert np.linalg.norm(fh) == pytest.approx(f_expected, rel=1e-12)
    np.testing.assert_allclose(fh / np.linalg.norm(fh), [-math.cos(a), -math.sin(a)], atol=1e-12)
    lateral = out[:, 1].reshape(NC, NL)
    assert np.all(lateral[:, :-1] == 0.0) and np.all(lateral[:, -1] < 0.0)   # +y edge only
    assert lp[sc.D_DEPTH] == pytest.approx(depth, rel=1e-12)


def test_evaluation_without_time_step_commits_nothing():
    """``dt = 0`` (the structure's force evaluations for reset / Jacobians) returns the forces of the
    committed call but leaves the grid, the tip state and ``lpar`` unchanged."""
    t = _terrain(0.01)
    lp = flat_lpar(NC, NL, LT, LL, SAND)
    state = np.zeros((NC * NL, sc.N_STATE))
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -0.03, velocity=(0.1, 0.0, 0.0))
    out1 = call_law(t, tips, rows, state, lp, DT)
    snap = [a.copy() for a in t.arrays()[1:10]], state.copy(), lp.copy()
    tips2, _ = flat_tips(NC, NL, LT, LL, CX, CY, -0.035, velocity=(0.1, 0.0, 0.0))
    out0 = call_law(t, tips2, rows, state, lp, 0.0)
    for a, b in zip(t.arrays()[1:10], snap[0]):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(state, snap[1])
    np.testing.assert_array_equal(lp, snap[2])
    assert out0[:, 2].sum() > out1[:, 2].sum()           # deeper: more force, evaluated only


def _rolling_patch(seed):
    """Tips of a ring segment (radius 0.4 m, 4 tips across) sunk into the soil and slipping, laid
    out with the HSSTM state rows, with a little noise on positions and frames."""
    rng = np.random.default_rng(seed)
    ns, ne, nc, nl = 48, 3, 2, 2
    ntip = nc * nl
    radius, width = 0.4, 0.15
    rows, tips = [], []
    for i in range(ns):
        for ic in range(nc):
            th = (i + (ic + 0.5) / nc - 0.5) * 2 * math.pi / ns
            if math.cos(th) > -0.93:
                continue
            for jm in range(ne):
                for il in range(nl):
                    er = np.array([math.sin(th), 0.0, math.cos(th)])
                    et = np.array([math.cos(th), 0.0, -math.sin(th)])
                    y = ((jm * nl + il) + 0.5) * width / (ne * nl) - width / 2
                    row = np.zeros(sk.N_TIPCOL)
                    row[0:3] = np.array([0.0, y, 0.37]) + radius * er + rng.normal(0, 1e-4, 3)
                    w = np.array([0.0, 2.8, 0.0])
                    row[3:6] = np.array([1.0, 0.05, 0.0]) + np.cross(w, row[0:3] - [0, 0, 0.37])
                    row[sk.T_ET:sk.T_ET + 3] = et
                    row[sk.T_EY + 1] = 1.0
                    row[sk.T_ER:sk.T_ER + 3] = er
                    row[sk.T_AREA] = 0.01 * 0.0125
                    tips.append(row)
                    rows.append((i * ne + jm) * ntip + ic * nl + il)
    lp_args = dict(n_elm=ne, n_tip=ntip, n_lat=nl)
    return np.array(tips), np.array(rows, dtype=np.int64), ns * ne * ntip, lp_args, radius, width


@pytest.mark.parametrize("seed", range(3))
def test_kernel_matches_numpy_reference_on_a_rolling_patch(seed):
    """Two consecutive committed calls (history, shear memory, release, bulldozing) on a curved,
    slipping patch: forces, tip states, the grid fields and the law memory agree with the NumPy
    reference to rounding (rel 1e-9: the two sum in different orders)."""
    tips, rows, n_rows, lp_args, radius, width = _rolling_patch(seed)
    grids = [_terrain(0.007, x0=-0.5), _terrain(0.007, x0=-0.5)]
    lps = []
    for _ in range(2):
        lp = pack_footprint(2 * math.pi * radius / 96, width / 6, width, soil=SAND, **lp_args)
        lp[sc.P_HAVE_RIM] = 1.0
        lp[sc.P_VC:sc.P_VC + 3] = (1.0, 0.05, 0.0)
        lps.append(lp)
    states = [np.zeros((n_rows, sc.N_STATE)), np.zeros((n_rows, sc.N_STATE))]
    for step in range(2):
        tp = tips.copy()
        tp[:, 0] += 0.004 * step
        tp[:, 2] -= 0.002 * step
        out_k = call_law(grids[0], tp.copy(), rows, states[0], lps[0], DT)
        tq = tp.copy()
        tq[:, sk.T_GAP:sk.T_GAP + 4] = call_gap(grids[1], tq)
        out_r = ref.soil_tip_contact(tq, rows, states[1], lps[1], grids[1].arrays(), DT)
        np.testing.assert_allclose(out_k, out_r, rtol=1e-9, atol=1e-9)
    assert out_k[:, 2].sum() > 100.0 and abs(out_k[:, 0].sum()) > 10.0
    np.testing.assert_allclose(states[0], states[1], rtol=1e-9, atol=1e-15)
    # the law's memory and diagnostics; the kernel's z_u ** n memo after them is a cache
    np.testing.assert_allclose(lps[0][:sc.P_MEMO_N], lps[1][:sc.P_MEMO_N], rtol=1e-9, atol=1e-12)
    for a, b in zip(grids[0].arrays()[1:10], grids[1].arrays()[1:10]):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)



def test_power_memo_is_a_pure_cache():
    """The kernel's ``z_u ** n`` memo only saves work: the rolling patch of the reference test,
    four committed calls sinking and moving on, with the memo emptied before every call gives
    the same forces, tip states, grid and law memory bit for bit as with the memo kept (whose
    hits are exercised from the second call on); a soil with another exponent on the same lpar
    empties the memo instead of using its values (same results as a fresh lpar)."""
    tips, rows, n_rows, lp_args, radius, width = _rolling_patch(0)
    runs = []
    for cold in (False, True):
        grid = _terrain(0.007, x0=-0.5)
        lp = pack_footprint(2 * math.pi * radius / 96, width / 6, width, soil=SAND, **lp_args)
        state = np.zeros((n_rows, sc.N_STATE))
        outs = []
        for step in range(4):
            tp = tips.copy()
            tp[:, 0] += 0.003 * step
            tp[:, 2] -= 0.001 * step
            if cold:
                lp[sc.P_MEMO_N] = np.nan
            outs.append(call_law(grid, tp, rows, state, lp, DT))
        runs.append((outs, state, lp[:sc.P_MEMO_N].copy(), [a.copy() for a in grid.arrays()[1:10]],
                     lp))
    (o0, s0, l0, g0, warm), (o1, s1, l1, g1, _) = runs
    keys = warm[sc.P_MEMO:sc.P_MEMO + 2 * sc.MEMO_SIZE ** 2:2]
    assert np.count_nonzero(~np.isnan(keys)) > 50      # the memo holds values
    for a, b in zip(o0 + [s0, l0] + g0, o1 + [s1, l1] + g1):
        np.testing.assert_array_equal(a, b)
    # the warm memo on a grid whose z_u differ from its keys, and on a soil with another
    # exponent: the same results as a fresh lpar (no stale value used)
    for soil, zu_scale in ((SAND, 1.01), (SAND.replace(n=0.7), 1.0)):
        res = []
        for lp in (warm.copy(), pack_footprint(2 * math.pi * radius / 96, width / 6, width,
                                               soil=soil, **lp_args)):
            lp[sc.P_SOIL:sc.P_SOIL + len(soil.packed())] = soil.packed()
            lp[sc.P_B:sc.P_DH + 1] = l0[sc.P_B:sc.P_DH + 1]
            lp[sc.P_BOX:sc.P_BOX + 4] = l0[sc.P_BOX:sc.P_BOX + 4]
            grid = _terrain(0.007, soil=soil, x0=-0.5)
            for a, b in zip(grid.arrays()[1:10], g0):
                a[...] = b
            grid.arrays().zu[...] *= zu_scale
            res.append(call_law(grid, tips.copy(), rows, s0.copy(), lp, DT))
        assert np.abs(res[1][:, 2]).sum() > 100.0
        np.testing.assert_array_equal(res[0], res[1])

def call_gap(terrain, tips):
    """Gap and ground normal of the tips on the grid (what the structure hands the law)."""
    gq = np.zeros((len(tips), 4))
    ground_query_points(GROUND_GRID, np.zeros(1), terrain.arrays(),
                        np.ascontiguousarray(tips[:, 0:3]), len(tips), gq)
    return gq


def test_law_needs_the_terrain_soil():
    """Selecting the law by name without the soil is refused with the way to do it; the kernel
    itself refuses (NaN forces) when no soil was bound; SoilTire refuses rigid ground."""
    with pytest.raises(InputError, match="SoilTire"):
        HsstmTire("michelin_ltx_235_85r16", contact_law="soil")
    t = _terrain(0.01)
    lp = flat_lpar(NC, NL, LT, LL, SAND)
    lp[sc.P_HAVE_SOIL] = 0.0
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -0.03)
    out = call_law(t, tips, rows, np.zeros((NC * NL, sc.N_STATE)), lp, DT)
    assert np.all(np.isnan(out[:, 0]))
    tire = SoilTire("michelin_ltx_235_85r16")
    with pytest.raises(InputError, match="deformable"):
        tire.check_terrain(GroundShape.flat(0.0))
    rigid = TerrainGrid(GridSpec(-1, -1, 2, 2, 0.02), None, deformable=False)
    with pytest.raises(InputError, match="deformable"):
        tire.check_terrain(rigid)


def test_reported_damping_is_the_velocity_derivative_of_the_soil_force():
    """The damping the law reports for the structure's implicit treatment (``O_DAMP`` along
    ``O_DDIR`` = up) is the derivative of the tip's vertical force with respect to its downward
    velocity, SPEC (160) ``C_ng v`` over the tip's share of the loaded cells (central differences,
    evaluation only, ``dt = 0``: the force is linear in the velocity, so round-off alone separates
    them); a tip moving up reports none (the damping is one-sided)."""
    t = _terrain(0.01)
    tips, rows = flat_tips(NC, NL, LT, LL, CX, CY, -0.03, velocity=(0.1, 0.0, -0.2))
    lp = flat_lpar(NC, NL, LT, LL, SAND)
    state = np.zeros((len(tips), sc.N_STATE))
    out = call_law(t, tips.copy(), rows, state.copy(), lp, 0.0)
    c = out[:, sk.O_DAMP]
    assert np.all(c > 0.0) and np.allclose(out[:, sk.O_DDIR:sk.O_DDIR + 3], [0.0, 0.0, 1.0])
    eps = 1e-4
    fz = []
    for dv in (eps, -eps):
        tq = tips.copy()
        tq[:, 5] += dv
        fz.append(call_law(t, tq, rows, state.copy(), lp, 0.0)[:, 2])
    assert np.allclose((fz[0] - fz[1]) / (2 * eps), -c, rtol=1e-6)
    assert c.sum() == pytest.approx(SAND.c_ng * NC * LT * NL * LL, rel=1e-9)
    up, _ = flat_tips(NC, NL, LT, LL, CX, CY, -0.03, velocity=(0.1, 0.0, 0.2))
    assert np.all(call_law(t, up, rows, state.copy(), lp, 0.0)[:, sk.O_DAMP] == 0.0)
