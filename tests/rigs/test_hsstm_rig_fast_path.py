"""The rig's compiled HSSTM loop against the general Python coupling path.

Independent reference: the Python path (``TireCoupling`` + ``HsstmTire.step`` / ``SoilTire.step``
+ the rig's Python controllers, logging and ``HsstmPassMonitor.update``). The compiled loop
(:mod:`hsstm_mj.rigs.hsstm_rig_fast`) performs the same floating-point operations in the same
order, so every channel, metric and HSSTM end output must be identical bit for bit (tolerance 0),
with the loop called in chunks of 97 steps: on soil with the speed servo and the PID with active
load control; over crossing passes (terrain tiles allocated mid-pass; the soil both leave behind
and its change counter compared too); on rigid ground with the LuGre brush and scripted slip /
toe / camber schedules; with a chirp toe command and the slip PID on the vehicle-dynamics slip.
The errors it raises must be the Python path's.
"""
import numpy as np
import pytest

from hsstm_mj.errors import SimulationBlowUp
from hsstm_mj.rigs import hsstm_rig_fast, single_wheel_fast
from hsstm_mj.run import prepare

SOIL = ["rig.settle_s=0.15", "rig.accel_s=0.1", "passes.distance_m=0.1", "scenario.plots=false",
        "rig.steady_fraction=0.5"]
CASES = {
    "soil_servo": ("rig_hsstm_basic", SOIL),
    "soil_pid_active_load": ("rig_hsstm_basic", SOIL + ["slip.control=\"pid\"",
                                                         "rig.load_mode=\"active\"",
                                                         "slip.value=0.2"]),
    "soil_crossing_passes": ("rig_hsstm_basic", SOIL + [
        "passes.count=2", "passes.start_x_m=[0.0, 0.3]", "passes.start_y_m=[0.0, -0.3]",
        "passes.heading_deg=[0.0, 90.0]", "passes.distance_m=0.15", "terrain.tile_nodes=8"]),
    "rigid_lugre_schedules": ("rig_hsstm_basic", [
        "rig.settle_s=0.1", "rig.accel_s=0.1", "passes.distance_m=0.3", "scenario.plots=false",
        "terrain.deformable=false", "wheel.contact_law=\"lugre\"", "slip.command=\"ramp\"",
        "slip.values=[0.0, 0.1]", "toe.command=\"steps\"", "toe.values_deg=[0.0, 2.0]",
        "toe.step_s=0.1", "camber.angle_deg=2.0", "slip.definition=\"vd\""]),
    "rigid_chirp_pid_kappa": ("rig_hsstm_basic", [   # the chirp needs two frequency segments
        "rig.settle_s=0.1", "rig.accel_s=0.1", "passes.distance_m=7.0", "scenario.plots=false",
        "terrain.deformable=false", "toe.command=\"chirp\"", "toe.angle_deg=1.0",
        "slip.control=\"pid\"", "slip.definition=\"vd\"", "slip.value=0.05",
        "rig.load_mode=\"active\""]),
}


def _same(a, b, what):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), what
        for key in a:
            _same(a[key], b[key], f"{what}.{key}")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=what)
    elif isinstance(a, float) and a != a:
        assert b != b, what
    else:
        assert a == b, what


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_loop_equals_python_path(case, monkeypatch):
    # short chunks: the loop is re-entered every 97 steps (mid-window, mid-sample interval)
    monkeypatch.setattr(single_wheel_fast, "CHUNK_STEPS", 97)
    name, sets = CASES[case]
    sc_f, sc_p = prepare(name, sets), prepare(name, sets)
    for k in range(sc_f.cfg["passes"]["count"]):
        monkeypatch.setattr(hsstm_rig_fast, "ENABLED", True)
        assert hsstm_rig_fast.eligible(sc_f, sc_f.make_tire())
        fast = sc_f._run_pass(k)
        monkeypatch.setattr(hsstm_rig_fast, "ENABLED", False)
        slow = sc_p._run_pass(k)
        assert set(fast.channels) == set(slow.channels)
        for ch, series in slow.channels.items():
            np.testing.assert_array_equal(fast.channels[ch].values, series.values, err_msg=ch)
        _same(fast.metrics, slow.metrics, "metrics")
        _same(fast.field, slow.field, "field")
        _same(fast.hsstm, slow.hsstm, "hsstm")
    if sc_f.soil is not None:
        # the soil changed every step: hfield mirrors (videos, the viewer) re-sync
        assert sc_f.terrain.version == sc_p.terrain.version >= sc_f.cfg["passes"]["count"] * 100
        for arr in ("h", "zu", "pu", "p", "jx"):
            np.testing.assert_array_equal(sc_f.terrain.arrays()._asdict()[arr],
                                          sc_p.terrain.arrays()._asdict()[arr], err_msg=arr)


def test_hsstm_passes_are_eligible_unless_observed(monkeypatch):
    """Eligibility: HSSTM on soil and on rigid ground, not with observers (a viewer, a video)."""
    monkeypatch.setattr(hsstm_rig_fast, "ENABLED", True)
    for sets in (SOIL, SOIL + ["terrain.deformable=false"]):
        sc = prepare("rig_hsstm_basic", sets)
        assert hsstm_rig_fast.eligible(sc, sc.make_tire())
        sc.observers.append(lambda model, data: None)
        assert not hsstm_rig_fast.eligible(sc, sc.make_tire())


def test_compiled_loop_raises_the_python_paths_error(monkeypatch):
    # 1 MN on muskeg: the structure blows up within a few steps (the blow-up check's message)
    sets = SOIL + ["soil.name=\"muskeg_petawawa\"", "rig.load_n=1e6", "slip.control=\"free\""]
    msgs = []
    for fast in (True, False):
        monkeypatch.setattr(hsstm_rig_fast, "ENABLED", fast)
        with pytest.raises(SimulationBlowUp) as err:
            prepare("rig_hsstm_basic", sets)._run_pass(0)
        msgs.append(str(err.value))
    assert msgs[0] == msgs[1] and "left the tire" in msgs[0]
