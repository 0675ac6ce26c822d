"""Trends of the HSSTM tire on soil in the single-wheel rig (dissertation 8.3-8.4.2, Figure 59) and
the numerical checks of the rig scenarios (docs/hsstm_soil.md, "Rig scenarios").

References and why the tolerances are what they are:
- the dissertation's reported trends (drawbar-pull coefficient ranking hard > medium > soft and its
  rise towards a plateau, Figure 59; smaller patch and more sinkage at higher inflation pressure;
  lateral force growing with slip angle while the longitudinal force falls; a right-angle crossing
  deeper than one rut and less than twice as deep, 8.3.1) asserted as orderings, with margins well
  above the run-to-run noise of the steady means (< 0.3 % of the load);
- Newton: at steady state the world vertical force on the wheel equals the applied load (1 %);
- convergence: halving the grid spacing, the structure's substep or the tread-tip spacing changes
  steady drawbar pull and sinkage by less than 3 % (the numbers are in docs/hsstm_soil.md), also
  at 5 % slip, where the shear is far from saturated and the build-up of the shear displacement
  along the patch decides the pull.

The short runs (0.3 s settle, 0.3 s acceleration, 0.6 m at constant speed: the torque PID holds the
slip within 0.2 m and the steady window is the last 0.24 m) are shared between tests by
module-scoped fixtures.
"""
import math

import numpy as np
import pytest

from hsstm_mj.errors import InputError
from hsstm_mj.run import prepare, run_scenario

SHORT = ["rig.settle_s=0.3", "rig.accel_s=0.3", "passes.distance_m=0.6", "scenario.plots=false"]
SOILS = ("soft_lete_t18", "medium_sandy_loam_t18", "hard_grenville_loam_t18")
W = 4000.0


def _series(tmp, name, sets):
    s = run_scenario(name, tmp / name, SHORT + sets)
    return s["series"]


def _rig(tmp, tag, sets):
    return run_scenario("rig_hsstm_basic", tmp / tag, SHORT + ['slip.control="pid"'] + sets)["metrics"]


@pytest.fixture(scope="module")
def drawbar(tmp_path_factory):
    """Table 18 soils x slips 5 / 20 / 40 % at the default discretisation."""
    rows = _series(tmp_path_factory.mktemp("drawbar"), "rig_hsstm_drawbar",
                   ["series.slips=[0.05, 0.2, 0.4]", "series.steady_state_solver=false"])
    return {(r["soil"], r["slip"]): r for r in rows}


@pytest.fixture(scope="module")
def pressure(tmp_path_factory):
    rows = _series(tmp_path_factory.mktemp("pressure"), "rig_hsstm_pressure",
                   ['series.soils=["soft_lete_t18"]'])
    return sorted(rows, key=lambda r: r["pressure_pa"])


@pytest.fixture(scope="module")
def combined(tmp_path_factory):
    """Medium sandy loam, 20 % slip, slip angles 0 / 5 / 10 deg, default discretisation."""
    rows = _series(tmp_path_factory.mktemp("combined"), "rig_hsstm_combined",
                   ["series.slips=[0.2]", "series.slip_angles_deg=[0.0, 5.0, 10.0]"])
    return sorted(rows, key=lambda r: r["slip_angle_deg"])


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    """The combined fixture's straight case (medium, 20 %) with the grid, the tread or the
    structure's substep refined, and the drawbar fixture's medium 5 % case at half the substep."""
    tmp = tmp_path_factory.mktemp("refined")
    med = 'soil.name="medium_sandy_loam_t18"'
    return {"grid": _rig(tmp, "grid", [med, "slip.value=0.2", "terrain.spacing_m=0.01"]),
            "tread": _rig(tmp, "tread", [med, "slip.value=0.2", "wheel.tread_tips_circ=4",
                                         "wheel.tread_tips_lat=4"]),
            "substep": _rig(tmp, "substep", [med, "slip.value=0.2", "wheel.substep_scale=0.5"]),
            "small_slip_half_substep": _rig(tmp, "small", [med, "slip.value=0.05",
                                                           "wheel.substep_scale=0.5"])}


@pytest.mark.slow
def test_drawbar_pull_ranks_hard_medium_soft_and_levels_off(drawbar):
    """Figure 59: at each slip DP/W ranks hard > medium > soft (margins > 0.05 W), and on each soil
    it rises with slip towards a plateau: the gain per unit slip from 20 to 40 % is less than a fifth
    of the gain from 5 to 20 %, and not negative beyond the noise of the steady means (0.3 % of the
    load: the hard soil's plateau is reached by 20 %, DP(40 %) - DP(20 %) = -0.001 W in the
    full-length table of docs/hsstm_soil.md and about as much in this short run)."""
    for slip in (0.05, 0.2, 0.4):
        soft, med, hard = (drawbar[(s, slip)]["drawbar_pull_coefficient"] for s in SOILS)
        assert hard > med + 0.05 and med > soft + 0.05, slip
    for soil in SOILS:
        d = [drawbar[(soil, s)]["drawbar_pull_coefficient"] for s in (0.05, 0.2, 0.4)]
        low, high = (d[1] - d[0]) / 0.15, (d[2] - d[1]) / 0.2
        assert d[0] > 0 and low > 0 and d[2] - d[1] > -0.003 and high < 0.2 * low, soil
        for s in (0.05, 0.2, 0.4):
            r = drawbar[(soil, s)]
            assert r["slip_terra"] == pytest.approx(s, abs=0.003)     # the PID holds the slip
            assert 0 < r["tractive_efficiency"] < 1 - s + 0.01


@pytest.mark.slow
def test_higher_pressure_smaller_patch_more_sinkage_on_soft_soil(pressure):
    """Soft LETE sand, 20 % slip, 100 / 200 / 300 kPa: the contact area falls and the sinkage rises
    monotonically with the pressure (the belt flattens less: its deflection falls too)."""
    area = [r["patch_area_m2"] for r in pressure]
    sink = [r["sinkage_m"] for r in pressure]
    belt = [r["belt_radial_deflection_max_m"] for r in pressure]
    assert [r["pressure_pa"] for r in pressure] == [100e3, 200e3, 300e3]
    assert area[0] > area[1] > area[2]
    assert sink[0] < sink[1] < sink[2]
    assert belt[0] > belt[1] > belt[2]


@pytest.mark.slow
def test_lateral_force_grows_with_slip_angle_while_longitudinal_falls(combined):
    """Medium soil, 20 % slip: |F_y| grows with the slip angle (F_y opposite to alpha, ISO-W) and the
    longitudinal force F_x (W-axis) falls; the measured slip angle follows the commanded one."""
    fy = [r["lateral_force_n"] for r in combined]
    fx = [r["longitudinal_force_n"] for r in combined]
    for r in combined:
        assert math.degrees(r["slip_angle_rad"]) == pytest.approx(r["slip_angle_deg"], abs=0.2)
    assert abs(fy[0]) < 0.01 * W
    assert 0 > fy[1] > fy[2]
    assert fx[0] > fx[1] > fx[2] > 0


@pytest.mark.slow
def test_right_angle_crossing_deeper_than_one_rut_less_than_two(tmp_path):
    """Figure 58 / 8.3.1 on loose sand (the medium Table 18 set leaves no rut, see the scenario):
    the depth where the second pass crossed the first rut lies between the second pass's own rut on
    fresh soil and twice it; the first pass leaves a rut."""
    m = run_scenario("rig_hsstm_multipass", tmp_path / "mp", ["scenario.plots=false"])["metrics"]
    single = m["rut_depth_m_pass2"]
    cross = m["crossing_depth_m_pass1_pass2"]
    assert m["rut_depth_m_pass1"] > 0.01 and single > 0.01
    assert single < cross < 2 * single
    assert abs(m["vertical_balance_error_pass1"]) < 0.01
    assert abs(m["vertical_balance_error_pass2"]) < 0.01


@pytest.mark.slow
def test_vertical_equilibrium_and_no_chatter(drawbar, combined, pressure, refined):
    """Every driven run: world vertical force = load within 1 % over the steady window; the tread
    tips that lose and regain contact within one tip pitch (chatter, HsstmPassMonitor) carry less
    than 0.1 % of the normal force and the spindle's normal force varies by less than 1 % of the
    load (standard deviation). On the 2 cm grid a few tread-edge tips graze the one-cell ramp at the
    edge of their own rut in the rear of the patch (up to 3 % of the entries at 100 kPa on soft
    sand, none on a 1 cm grid): they count as chatter but carry almost no load."""
    rows = list(drawbar.values()) + combined + pressure + list(refined.values())
    for r in rows:
        assert abs(r["vertical_balance_error"]) < 0.01
        assert r["contact_entries"] > 50
        assert r["contact_chatter_load"] < 1e-3
        assert r["fz_std_n"] < 0.01 * W


@pytest.mark.slow
def test_grid_substep_and_tread_convergence_at_20_percent_slip(drawbar, combined, refined):
    """Medium soil, 20 % slip: halving the grid spacing (2 -> 1 cm), the structure's substep, or the
    tread-tip spacing (2 x 2 -> 4 x 4 tips per mass) changes the steady drawbar pull and sinkage by
    less than 3 %."""
    base = combined[0]
    for other in (refined["grid"], refined["tread"], refined["substep"]):
        assert other["drawbar_pull_n"] == pytest.approx(base["drawbar_pull_n"], rel=0.03)
        assert other["sinkage_m"] == pytest.approx(base["sinkage_m"], rel=0.03)


@pytest.mark.slow
def test_substep_convergence_at_small_slip(drawbar, refined):
    """Medium soil, 5 % slip: halving the structure's substep changes the steady drawbar pull by
    less than 3 % (the shear displacement follows the tips' displacement, not a substep-dependent
    velocity: docs/hsstm_soil.md)."""
    default = drawbar[("medium_sandy_loam_t18", 0.05)]["drawbar_pull_n"]
    half = refined["small_slip_half_substep"]["drawbar_pull_n"]
    assert half == pytest.approx(default, rel=0.03)


def test_series_noise_is_seeded_and_repeats_differ():
    """Same seed: the same applied loads and slip commands; another seed: different ones; the three
    repeats of a level differ and stay within 4 standard deviations of the nominal values."""
    a = prepare("rig_hsstm_longitudinal").levels
    b = prepare("rig_hsstm_longitudinal").levels
    c = prepare("rig_hsstm_longitudinal", seed=7).levels
    assert a == b and a != c
    assert len(a) == 27 and {lv["repeat"] for lv in a} == {0, 1, 2}
    loads = np.array([lv["load_applied_n"] for lv in a])
    slips = np.array([lv["slip_command"] - lv["slip"] for lv in a])
    assert len(set(loads.round(6))) == 27
    assert np.all(np.abs(loads / 4000.0 - 1.0) < 4 * 0.015)
    assert np.all(np.abs(slips) < 4 * 0.005)


@pytest.mark.parametrize("name, sets, key", [
    ("rig_hsstm_basic", ["terrain.width_m=0.15"], "terrain.width_m"),
    ("rig_rigid_basic", ["wheel.pressure_pa=1e5"], "wheel.pressure_pa"),
    ("rig_rigid_basic", ["wheel.substep_scale=0.5"], "wheel.substep_scale"),
    ("rig_rigid_drawbar", ["series.pressures_pa=[1e5, 2e5]"], "series.pressures_pa"),
    ("rig_hsstm_longitudinal", ["series.repeats=1"], "series.repeats"),
    ("rig_hsstm_lateral", ["series.slip_angles_deg=[0.0, 30.0]"], "series.slip_angles_deg"),
    ("rig_hsstm_lateral", ["series.slip_angles_deg=[4.0, 4.0]"], "series.slip_angles_deg"),
    ("rig_hsstm_pressure", ["series.pressures_pa=[5e3]"], "series.pressures_pa"),
    ("rig_hsstm_lateral", ['toe.command="steps"', "toe.values_deg=[0.0, 4.0]"], "toe.command"),
])
def test_bad_input_is_refused_before_any_simulation(name, sets, key):
    """A tire wider than the terrain strip, HSSTM-only options on another tire, noise without
    repeats, out-of-range or repeated levels: InputError naming the key, before any step."""
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        prepare(name, sets)
