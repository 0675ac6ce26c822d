"""Bevameter runs: loop shapes asserted numerically from the time series, force = p x area with a
discretisation error that falls under grid refinement, determinism, and bad input handling.

References: the closed-form soil laws (SPEC (150), (151), (154)-(158)); the plate is flat and does not
move laterally, so every node under it carries the same history and the pressure per loaded cell equals
the law to rounding; only the count of nodes inside the plate differs from the nominal area.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hsstm_mj.rigs.bevameter import plate_geometry
from hsstm_mj.run import run_scenario
from hsstm_mj.soil import laws_numba as laws
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.terrain.grid_numba import load_flat_punch


def _run(tmp_path, name, *sets):
    out = tmp_path / name
    run_scenario(name, out, list(sets))
    ts = np.load(out / "timeseries.npz")
    return out, {k: ts[k] for k in ts.files}


def _segments(ts):
    """Masks of loading (z increasing) and unloading (z decreasing) samples."""
    dz = np.gradient(ts["sinkage"])
    return dz > 0, dz < 0


@pytest.fixture(scope="module")
def sand(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("bev"), "bevameter_loose_sand", "scenario.duration_s=3.0",
                "scenario.timestep_s=0.0005", "motion.frequency_hz=1.0",
                "motion.amplitude_growth_m_per_s=0.02")


def test_mineral_loop_shape(sand):
    out, ts = sand
    soil = load_soil("loose_sand_t10").packed()
    gm = plate_geometry("circle", 0.1, 0, 0)
    z, area = ts["sinkage"], ts["loaded_area"]
    p_cell = np.where(area > 0, ts["force_z"] / np.where(area > 0, area, 1), 0.0)
    zu, pu = ts["z_u"], ts["p_u"]
    # k_u = k_0 + A_u z_u, floored at the secant p_u/z_u (soil decision, docs/soil.md)
    k_u = np.array([laws.effective_unloading_stiffness(soil, a, b) for a, b in zip(zu, pu)])
    loading, unloading = _segments(ts)
    in_contact = p_cell > 0
    # 1. virgin loading: z at the running maximum -> closed-form Bekker (damping adds C v: remove it)
    damping = np.array([laws.damping_stress(soil, v) for v in ts["plate_speed_down"]])
    virgin = in_contact & loading & (z >= zu - 1e-12) & (z > 0.005)
    p_law = (soil[laws_layout("I_KC")] / gm["b_m"] + soil[laws_layout("I_KPHI")]) * \
        z[virgin] ** soil[laws_layout("I_N")]
    assert virgin.sum() > 100
    np.testing.assert_allclose(p_cell[virgin] - damping[virgin], p_law, rtol=1e-9)
    # 2. unloading: on the line p_u - k_u (z_u - z)
    unl = in_contact & unloading & (z < zu - 1e-4)
    assert unl.sum() > 50
    line = pu[unl] - k_u[unl] * (zu[unl] - z[unl])
    np.testing.assert_allclose(p_cell[unl], line + damping[unl], rtol=1e-9, atol=1e-6)
    # 3. zero pressure at and below the plastic sinkage z_u - p_u/k_u
    free = (z < ts["plastic_sinkage"] - 1e-4) & (z > 0)
    assert free.sum() > 50 and np.all(ts["force_z"][free] == 0.0)
    # 4. reloading climbs the same line and rejoins the virgin curve at z_u
    rel = in_contact & loading & (z < zu - 1e-4)
    assert rel.sum() > 50
    np.testing.assert_allclose(p_cell[rel] - damping[rel],
                               pu[rel] - k_u[rel] * (zu[rel] - z[rel]), rtol=1e-9, atol=1e-6)
    # plastic sinkage grows cycle after cycle
    assert ts["plastic_sinkage"][-1] > 0.01
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["channels"]["pressure"]["unit"] == "Pa"
    # the time stepping alone is part of the run's wall time (set-up and plots are the rest)
    assert 0.0 < summary["rtf_stepping"] * summary["sim_time_s"] < summary["wall_time_s"]
    for png in ("pressure_sinkage.png", "sinkage_history.png", "plate_height.png"):
        assert (out / png).stat().st_size > 10_000


def laws_layout(name):
    from hsstm_mj.soil import layout

    return getattr(layout, name)


def test_muskeg_pressure_drops_at_critical_sinkage(tmp_path):
    _, ts = _run(tmp_path, "bevameter_muskeg", "scenario.duration_s=4.0", "motion.frequency_hz=1.0",
                 "motion.amplitude_growth_m_per_s=0.075")
    soil = load_soil("muskeg_petawawa").packed()
    zb = soil[laws_layout("I_ZB")]
    z, p = ts["sinkage"], ts["pressure"]
    assert z.max() > zb + 0.02
    first_past = np.argmax(z > zb)
    before = p[max(0, first_past - 5):first_past].max()
    after = p[first_past + 1:first_past + 6].max()
    assert after < 0.8 * before  # the mat fails: a clear drop, not a kink


def test_snow_rise_failure_second_rise(tmp_path):
    _, ts = _run(tmp_path, "bevameter_snow", "scenario.duration_s=4.0", "motion.frequency_hz=1.0",
                 "motion.amplitude_growth_m_per_s=0.045")
    soil = load_soil("snow_petawawa").packed()
    p_fail = soil[laws_layout("I_P_ICE_FAIL")]
    p = ts["pressure"]
    loaded = np.maximum.accumulate(ts["sinkage"]) == ts["sinkage"]  # on the virgin envelope
    k_fail = np.argmax(p > 0.95 * p_fail * 0.9)
    assert p[:k_fail + 50].max() > 0.8 * p_fail  # first rise reaches the failure pressure region
    i_drop = int(np.argmax(np.diff(p) < -0.2 * p_fail))
    assert i_drop > 0  # failure: a sudden drop
    assert p[i_drop + 1:].max() > p[i_drop + 1] * 1.5  # second rise after failure
    assert loaded.sum() > 100


def test_plate_force_converges_with_grid_refinement():
    soil = load_soil("loose_sand_t10")
    vec = soil.packed()
    radius = 0.1
    gm = plate_geometry("circle", radius, 0, 0)
    z = 0.03
    p_law = laws.virgin_pressure(vec, z, gm["b_m"], gm["r_eq_m"], gm["d_h_m"], 0.0)[0]
    errors = []
    for spacing in (0.02, 0.01, 0.005, 0.0025):
        ter = TerrainGrid(GridSpec(-0.3, -0.3, 0.6, 0.6, spacing), soil)
        ter.ensure_region(-0.12, 0.12, -0.12, 0.12)
        # centre off the node lattice so the count of enclosed nodes is not a lucky symmetric case
        f, area, _ = load_flat_punch(ter.arrays(), vec, 0.0013, 0.0007, 0, radius, radius, 0.0, -z,
                                     0.0, gm["b_m"], gm["r_eq_m"], gm["d_h_m"])
        errors.append(abs(f / (p_law * gm["area_m2"]) - 1.0))
    # the error of counting lattice points in a circle falls roughly like spacing^1.5 (Gauss circle
    # problem): require a clear overall decrease and < 0.5 % at 2.5 mm
    assert errors[-1] < 0.005
    assert errors[-1] < errors[0] / 4
    assert max(errors[1:]) < errors[0] * 1.01


def test_two_runs_are_bit_identical(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        run_scenario("bevameter_loose_sand", out, ["scenario.duration_s=0.5"])
    assert (a / "timeseries.npz").read_bytes() == (b / "timeseries.npz").read_bytes()


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hsstm_mj.cli", *args], cwd=cwd,
                          capture_output=True, text=True)


@pytest.mark.parametrize("case, needle", [
    (["--set", "soil.name=no_such_soil"], "no_such_soil"),
    (["--set", "plate.radius_m=-1"], "plate.radius_m"),
    (["--set", "plate.colour=1"], "plate.colour"),
    (["--set", "scenario.timestep_s=1"], "scenario.timestep_s"),
])
def test_bad_input_fails_cleanly(tmp_path, case, needle):
    out = tmp_path / "out"
    r = _cli("run", "bevameter_loose_sand", "--out", str(out), *case, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert not out.exists() and not list(tmp_path.glob(".out*"))


def test_bad_soil_file_and_malformed_scenario(tmp_path):
    soil_src = Path(load_soil("loose_sand_t10").path).read_text()
    bad = tmp_path / "neg.toml"
    bad.write_text(soil_src.replace("911.4", "-911.4"))
    sc = tmp_path / "s.toml"
    sc.write_text(f'[scenario]\nkind = "bevameter"\nduration_s = 0.1\n[soil]\nname = "{bad}"\n')
    r = _cli("run", str(sc), "--out", str(tmp_path / "o1"), cwd=tmp_path)
    assert r.returncode == 2 and "k_phi" in r.stderr and str(bad) in r.stderr
    assert not (tmp_path / "o1").exists()
    sc.write_text('[scenario\nkind = "bevameter"\n')
    r = _cli("run", str(sc), "--out", str(tmp_path / "o2"), cwd=tmp_path)
    assert r.returncode == 2 and "malformed TOML" in r.stderr and str(sc) in r.stderr
    assert not (tmp_path / "o2").exists()
