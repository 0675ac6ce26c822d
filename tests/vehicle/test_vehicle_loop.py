"""Stepping: the compiled loop, the Python loop and the interface path give the same run;
reruns are bit-identical.

References: the Python loop ``mj_step1; vehicle_step; mj_step2`` (the compiled loop calls the same
MuJoCo library functions and the same kernel, so bit-identity is required); the general
TireCoupling path (same physics, different floating-point order: agreement to round-off growth
over the run, 1e-6 relative).
"""
import numpy as np
import pytest

from hsstm_mj.run import run_scenario

from .conftest import base_config

STEP = {"steering": {"input": "step", "amplitude_deg": 1.0, "start_s": 0.2, "ramp_s": 0.1}}


def test_compiled_loop_is_bit_identical_to_python_loop(make_scenario):
    logs = []
    for observe in (False, True):
        sc = make_scenario(**STEP, scenario={"duration_s": 0.8})
        sim = sc.build()
        if observe:
            sim.observers.append(lambda m, d: None)   # forces one Python step at a time
        sim.run()
        logs.append(sim.log.copy())
    assert np.array_equal(logs[0], logs[1], equal_nan=True)
    assert np.isfinite(logs[0]).all()


def test_interface_path_matches_compiled_path(make_scenario):
    ch = []
    for path in ("compiled", "interface"):
        sc = make_scenario(**STEP, scenario={"duration_s": 0.6}, tires={"path": path})
        sim = sc.build()
        sim.run()
        ch.append(sim.channels())
    for name in ("yaw_rate", "a_y", "speed", "roll", "Fz_fl", "Fy_fr", "Fx_rl", "slip_angle_rr"):
        a, b = ch[0][name], ch[1][name]
        scale = max(np.max(np.abs(a)), 1e-12)
        assert np.max(np.abs(a - b)) <= 1e-6 * scale, name
    assert np.max(np.abs(ch[0]["yaw_rate"])) > 0.05  # the car did turn


def test_rerun_is_bit_identical(tmp_path):
    cfg = base_config(**STEP, scenario={"duration_s": 0.5, "seed": 3})
    a = run_scenario(cfg, tmp_path / "a")
    b = run_scenario(cfg, tmp_path / "b")
    assert (tmp_path / "a" / "timeseries.npz").read_bytes() == \
        (tmp_path / "b" / "timeseries.npz").read_bytes()
    assert a["metrics"] == b["metrics"]


def test_video_overlay_shows_the_tyre_forces(make_scenario):
    """The video/viewer overlay follows the chassis, which carries no applied force: the scenario's
    hooks give the four tyre forces instead. Reference: vertical equilibrium (driving straight on
    flat ground, the tyres' vertical forces carry the vehicle's weight; 1 % for the suspension
    still settling after 0.5 s), and the readout lists the same forces."""
    from hsstm_mj.viz.overlay import readout
    from hsstm_mj.viz.scene import body_forces

    sc = make_scenario(scenario={"duration_s": 0.5})
    sim = sc.build()
    sim.observers.append(lambda m, d: None)
    sim.run()
    forces = body_forces(sc, sc.model, sc.data, int(sc.vehicle.chassis))
    assert len(forces) == 4
    fz = sum(f[2] for _, f in forces)
    assert fz == pytest.approx(sc.vehicle.static.weight_n, rel=0.01)
    for (p, _), b in zip(forces, sc.vehicle.wheels):
        assert np.allclose(p, sc.data.xipos[b])
    rows = dict(readout(sc, sc.model, sc.data, int(sc.vehicle.chassis), None))
    assert rows["F_z fl fr rl rr"].endswith(" N")
    assert sum(float(v) for v in rows["F_z fl fr rl rr"][:-2].split()) == pytest.approx(fz, abs=3.0)
