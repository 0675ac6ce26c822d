"""The rig's compiled rigid-wheel loop and the rigid-wheel kernel's inlined soil law.

Independent references:
- the general Python coupling path (``TireCoupling`` + ``RigidWheel.step`` + the rig's Python
  controllers and logging): the compiled loop (:mod:`hsstm_mj.rigs.single_wheel_fast`) performs the
  same floating-point operations in the same order, so every channel and metric must be identical
  bit for bit (tolerance 0), including multi-pass runs that cross (terrain tiles allocated
  mid-pass), scripted toe / camber / slip schedules, active load control and the Wong-Reece stress
  option, with the loop called in chunks of 97 steps, and the errors it raises;
- the scalar soil law :func:`hsstm_mj.soil.laws_numba.normal_pressure` (itself checked against the
  NumPy reference in tests/soil): the kernel inlines the Bekker branch with a ``z_u ** n`` cache, so
  each loaded node's new pressure and history must equal the scalar law applied to the node's
  state before the step, exactly, through loading, unloading, reloading and contact-width changes.
"""
import numpy as np
import pytest

from hsstm_mj.errors import SimulationBlowUp
from hsstm_mj.rigs import single_wheel_fast
from hsstm_mj.run import prepare
from hsstm_mj.soil import laws_numba as soil_laws
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.wheel import rigid_numba as rk

SHORT = ["rig.settle_s=0.3", "rig.accel_s=0.2", "passes.distance_m=0.3", "scenario.plots=false"]
CASES = {
    "servo": ["slip.control=\"speed_servo\"", "slip.value=0.2"],
    "pid_active_load": ["rig.load_mode=\"active\"", "slip.value=0.15"],
    "schedules_wong_reece": ["wheel.stress_distribution=\"wong_reece\"", "slip.command=\"ramp\"",
                             "slip.values=[0.0, 0.3]", "toe.command=\"steps\"",
                             "toe.values_deg=[0.0, 4.0]", "toe.step_s=0.2",
                             "camber.angle_deg=3.0"],
    "crossing_passes": ["passes.count=2", "passes.start_x_m=[0.0, 0.4]",
                        "passes.start_y_m=[0.0, -0.4]", "passes.heading_deg=[0.0, 90.0]",
                        "passes.distance_m=0.6", "terrain.tile_nodes=12"],
}


def _pass(sets, fast, monkeypatch, k=0, sc=None):
    monkeypatch.setattr(single_wheel_fast, "ENABLED", fast)
    sc = sc or prepare("rig_rigid_basic", sets)
    return sc, sc._run_pass(k)


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_loop_equals_python_path(case, monkeypatch):
    # short chunks: the loop is re-entered every 97 steps
    monkeypatch.setattr(single_wheel_fast, "CHUNK_STEPS", 97)
    sets = SHORT + CASES[case]
    n_pass = 2 if case == "crossing_passes" else 1
    sc_f = prepare("rig_rigid_basic", sets)
    sc_p = prepare("rig_rigid_basic", sets)
    for k in range(n_pass):
        _, fast = _pass(sets, True, monkeypatch, k, sc_f)
        _, slow = _pass(sets, False, monkeypatch, k, sc_p)
        assert set(fast.channels) == set(slow.channels)
        for name, ch in slow.channels.items():
            np.testing.assert_array_equal(fast.channels[name].values, ch.values, err_msg=name)
        assert fast.metrics.keys() == slow.metrics.keys()
        for key, v in slow.metrics.items():
            assert fast.metrics[key] == v or (v != v and fast.metrics[key] != fast.metrics[key]), key
        for key in slow.field:
            np.testing.assert_array_equal(fast.field[key], slow.field[key], err_msg=key)
    # the soil both passes leave behind is the same
    for name in ("h", "zu", "pu", "p", "jx"):
        np.testing.assert_array_equal(sc_f.terrain.arrays()._asdict()[name],
                                      sc_p.terrain.arrays()._asdict()[name], err_msg=name)


def test_compiled_loop_raises_the_python_paths_error(monkeypatch):
    # 1 MN on muskeg: the wheel sinks through the rig's travel within a few steps
    sets = SHORT + ["soil.name=\"muskeg_petawawa\"", "rig.load_n=1e6", "slip.control=\"free\""]
    msgs = []
    for fast in (True, False):
        with pytest.raises(SimulationBlowUp) as err:
            _pass(sets, fast, monkeypatch)
        msgs.append(str(err.value))
    assert msgs[0] == msgs[1] and "sank through the rig's travel" in msgs[0]


def test_observers_keep_the_python_path(monkeypatch):
    sc = prepare("rig_rigid_basic", SHORT)
    sc.observers.append(lambda model, data: None)
    assert not single_wheel_fast.eligible(sc, sc.make_tire())
    sc.observers.clear()
    assert single_wheel_fast.eligible(sc, sc.make_tire())


def test_inlined_bekker_law_equals_the_scalar_law():
    soil = load_soil("medium_sandy_loam_t18")
    ter = TerrainGrid(GridSpec(-1.0, -0.5, 2.0, 1.0, 0.01), soil)
    ter.ensure_region(-1.0, 1.0, -0.5, 0.5)
    arr, sv = ter.arrays(), ter.soil_vector
    radius, width = 0.3, 0.2
    nodes = [np.zeros((20000, 3), dtype=np.int64) for _ in range(2)]
    field = np.zeros((20000, rk.N_FIELD))
    out, wr = np.zeros(rk.N_OUT), np.zeros(rk.N_WR)
    memo = np.full((64, 64, 2), np.nan)
    iw, fw = np.zeros((rk.N_IW, 20000), dtype=np.int64), np.zeros((rk.N_FW, 20000))
    n_psi, n_lat = rk.rim_bin_counts(radius, width, 0.01)
    rim = (np.zeros((n_psi, n_lat, 3)), np.full((n_psi, n_lat), -1, dtype=np.int64),
           np.zeros(2, dtype=np.int64))
    n_prev = 0
    checked = {"virgin": 0, "elastic": 0, "stiffer": 0}
    # press, lift, press deeper, roll forward, with the contact width changing between steps
    heights = np.concatenate([np.linspace(-0.002, -0.02, 8), np.linspace(-0.02, -0.012, 5),
                              np.linspace(-0.005, -0.03, 8), np.full(10, -0.03)])
    for k, dz in enumerate(heights):
        b = (0.2, 0.12, 0.25)[k % 3]
        x = 0.0 if k < 21 else 0.01 * (k - 20)
        centre = np.array([x, 0.0, radius + dz])
        before = {f: arr._asdict()[f].copy() for f in ("z0", "zu", "pu", "flag")}
        prev, cur = nodes[k % 2], nodes[(k + 1) % 2]
        n = rk.rigid_wheel_step(arr, sv, centre, np.array([0.0, 1.0, 0.0]),
                                np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3), radius, width,
                                b, 0.1, 0.1, 0.0, 1e-3, False, wr, prev, n_prev, cur, False, field,
                                out, memo, iw, fw, *rim)
        assert n >= 0
        for sl, li, lj in cur[:n]:
            i = np.s_[sl, li, lj]
            z0, zu, pu, flag = (before[f][i] for f in ("z0", "zu", "pu", "flag"))
            sink = z0 - arr.h[i]  # the loaded node sits on the wheel surface
            p, zu_n, pu_n, flag_n = soil_laws.normal_pressure(sv, sink, zu, pu, flag, b, 0.1, 0.1)
            assert (arr.p[i], arr.zu[i], arr.pu[i], arr.flag[i]) == (p, zu_n, pu_n, flag_n)
            kind = "virgin" if sink >= zu else "elastic"
            if zu > 0 and soil_laws.virgin_pressure(sv, zu, b, 0.1, 0.1, flag)[0] > pu:
                kind = "stiffer" if sink >= zu else kind
            checked[kind] += 1
        n_prev = n
    assert min(checked.values()) > 50, checked  # every branch of the law was exercised
