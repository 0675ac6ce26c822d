"""The soil contact law driving a wheel: rigid ring of tips vs the rigid wheel, and the HSSTM tire.

Independent references: :mod:`hsstm_mj.wheel.rigid` (node-based rigid wheel on the same grid and
soil, written separately), Newton's law for the carriage and the belt (spindle load + belt weight =
what the grid carries), convergence under grid and tread refinement, and the expected ordering of
the dissertation's rigid / elastic operating modes (Figure 10): the softer the soil relative to the
inflation pressure, the rounder the tire stays.
"""
import numpy as np
import pytest

from hsstm_mj.soil import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire.ground_shapes import GroundShape
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.params import load_tire
from hsstm_mj.tire.soil_contact import SoilTire
from hsstm_mj.wheel.rigid import RigidWheel, RigidWheelParams

from .support import RingOfTips, roll

SAND = load_soil("loose_sand_t10")
LTX = "michelin_ltx_235_85r16"
W = 4000.0


def _grid(spacing, soil=SAND, y_shift=0.0, length=4.0):
    # y_shift puts the tread edges (+-0.09 m) between node columns for every spacing used, so the
    # inclusive edge test of the rigid wheel and the half-open one of the tips load the same nodes
    return TerrainGrid(GridSpec(-1.0, -0.5 + y_shift, length, 1.0, spacing), soil)


def _steady(rec, key, start=0.6):
    return float(np.mean(rec[key][int(start * len(rec[key])):]))


def _roll(model, terrain, radius, slip, load=W, duration=1.2):
    r = roll(model, terrain, load=load, radius=radius, slip=slip, duration=duration)
    return {k: _steady(r, k) for k in ("Fx", "Fz", "sinkage", "z")}


@pytest.mark.slow
@pytest.mark.parametrize("spacing,y_shift", [(0.02, 0.0), (0.01, 0.005)])
def test_ring_of_tips_reproduces_the_rigid_wheel(spacing, y_shift):
    """A rigid ring of tips (the LTX tread layout, 60 x 2 around, 5 x 2 across) through the soil law
    and the rigid wheel of the same radius and width, rolling at 10 % slip on loose sand under 4 kN:
    steady sinkage within 2 % and drawbar pull within 2 %. Residual differences: the rigid wheel
    integrates each node's shear displacement in the soil frame, the tips in the tire frame (Wong's
    (18)), and the tread is 120 flat facets."""
    radius, width = 0.40295, 0.18
    ring = _roll(RingOfTips(radius, width, SAND), _grid(spacing, y_shift=y_shift), radius, 0.1)
    rigid = _roll(RigidWheel(RigidWheelParams(radius, width)), _grid(spacing, y_shift=y_shift),
                  radius, 0.1)
    assert ring["Fz"] == pytest.approx(W, rel=0.01)
    assert ring["sinkage"] == pytest.approx(rigid["sinkage"], rel=0.02)
    assert ring["Fx"] == pytest.approx(rigid["Fx"], rel=0.02)
    assert ring["Fx"] > 0.3 * W      # a real tractive case: thrust well above the resistances


@pytest.mark.slow
def test_ring_results_converge_under_grid_and_tread_refinement():
    """Ring of tips at 10 % slip on grids of 4, 2, 1 and 0.5 cm: the differences of sinkage and
    drawbar pull to the 0.5 cm result shrink with every refinement (the 4 cm grid is coarser than
    the 2 cm tips) and are below 0.5 % (sinkage) and 1 % (pull) at 1 cm; a tread 4x finer (120 x 2
    tips around, 20 across) changes the 1 cm results by less than 1 %."""
    radius, width = 0.40295, 0.18
    runs = {}
    for spacing, shift in ((0.04, 0.0), (0.02, 0.0), (0.01, 0.005), (0.005, 0.0025)):
        runs[spacing] = _roll(RingOfTips(radius, width, SAND), _grid(spacing, y_shift=shift),
                              radius, 0.1)
    fine = runs[0.005]
    for key, tol in (("sinkage", 0.005), ("Fx", 0.01)):
        err = [abs(runs[s][key] / fine[key] - 1.0) for s in (0.04, 0.02, 0.01)]
        assert err[0] > err[1] > err[2], (key, err)
        assert err[2] < tol, (key, err)
    tread = _roll(RingOfTips(radius, width, SAND, n_seg=120, n_lat=4),
                  _grid(0.01, y_shift=0.005), radius, 0.1)
    assert tread["sinkage"] == pytest.approx(runs[0.01]["sinkage"], rel=0.01)
    assert tread["Fx"] == pytest.approx(runs[0.01]["Fx"], rel=0.01)


@pytest.mark.slow
def test_flexible_tire_converges_under_grid_and_tread_refinement():
    """The LTX at its default discretisation rolling at 10 % slip on loose sand: drawbar pull on the
    4 cm grid (cells twice the tip size) within 4 % of the 1 cm result, on the 2 cm grid within 2 %,
    rim height within 0.5 mm on both; moving the 2 cm grid
    by a third of a cell sideways changes the pull by less than 1 % (no dependence on where the
    tread edges fall); a tread of 4 x 4 tips per mass instead of 2 x 2 changes the 1 cm pull by
    less than 1 %."""
    p = load_tire(LTX)
    runs = {sp: _roll(SoilTire(p), _grid(sp, y_shift=sh), p.unloaded_radius, 0.1)
            for sp, sh in ((0.04, 0.0), (0.02, 0.0), (0.01, 0.005))}
    ref = runs[0.01]
    for sp, tol in ((0.04, 0.04), (0.02, 0.02)):
        assert runs[sp]["Fx"] == pytest.approx(ref["Fx"], rel=tol), sp
        assert abs(runs[sp]["z"] - ref["z"]) < 5e-4, sp
    shifted = _roll(SoilTire(p), _grid(0.02, y_shift=0.02 / 3), p.unloaded_radius, 0.1)
    assert shifted["Fx"] == pytest.approx(runs[0.02]["Fx"], rel=0.01)
    fine = _roll(SoilTire(p.replace(n_tread_circ=4, n_tread_lat=4)), _grid(0.01, y_shift=0.005),
                 p.unloaded_radius, 0.1)
    assert fine["Fx"] == pytest.approx(ref["Fx"], rel=0.01)
    assert ref["Fx"] > 0.25 * W


def _settle(tire, ground, load=W, duration=0.6):
    """Press the tire statically (no spin, no travel) under ``load``; returns the carriage record."""
    return roll(tire, ground, load=load, radius=tire.params.unloaded_radius, speed=0.0,
                duration=duration)


def _flattening(tire):
    """Local flattening of the belt [m]: belt radius minus the smallest distance of a belt mass from
    the centre of the belt ring (mean of the masses) in the wheel plane; the rigid offset of the
    whole ring against the rim (sidewall compression) is not counted."""
    c = tire.x.mean(axis=0)
    return tire.params.belt_radius - np.hypot(tire.x[:, 0] - c[0], tire.x[:, 2] - c[2]).min()


def test_static_vertical_equilibrium_spindle_belt_and_grid():
    """Settled static press on a frictionless, cohesionless, undamped sand (no shear, no damping: the
    grid's normal pressure is the only vertical contact force; the one-sided damping of (160) would
    rectify the belt's residual vibration into a mean force). Over the last 30 % of the press: the
    carriage is at
    rest, the spindle load is W within 1 %, and spindle load + belt weight equals the vertical force
    the grid carries (sum of node pressure x cell) within 1 % (Newton on the belt); the law's
    diagnostic of that sum equals the grid's pressure field read back."""
    soil = SAND.replace(c=0.0, phi=0.0, c_ng=0.0)
    tire = SoilTire(LTX)
    grid = _grid(0.02, soil, length=2.0)
    rec = roll(tire, grid, load=W, radius=tire.params.unloaded_radius, speed=0.0, duration=0.8,
               channels=("Fz_grid",))
    belt_weight = tire.params.belt_mass * tire.params.gravity
    assert abs(_steady(rec, "vz", 0.7)) < 1e-3
    assert _steady(rec, "Fz", 0.7) == pytest.approx(W, rel=0.01)
    assert _steady(rec, "Fz", 0.7) + belt_weight == pytest.approx(_steady(rec, "Fz_grid", 0.7),
                                                                  rel=0.01)
    _, _, p = grid.sample("p", -1.0, 1.0, -0.5, 0.5)
    assert p.sum() * 0.02 ** 2 == pytest.approx(tire.lpar[sc.D_FZ_GRID], rel=1e-9)


@pytest.mark.slow
def test_rolling_vertical_equilibrium():
    """Steady rolling at 10 % slip: the step-averaged spindle load equals W within 1 % and the
    step-averaged sum of the soil forces on the tips equals W plus the belt weight within 1 % (the
    structure passes the soil forces to the rim)."""
    tire = SoilTire(LTX)
    rec = roll(tire, _grid(0.02), load=W, radius=tire.params.unloaded_radius, slip=0.1,
               duration=1.0, channels=("Fz_contact",))
    belt_weight = tire.params.belt_mass * tire.params.gravity
    assert _steady(rec, "Fz", 0.5) == pytest.approx(W, rel=0.01)
    assert _steady(rec, "Fz_contact", 0.5) == pytest.approx(W + belt_weight, rel=0.01)
    assert rec["sinkage"][-1] > 0.02


def test_rigid_and_elastic_modes_come_out_of_the_soil_stiffness():
    """Same tire, same 4 kN static load on soft LETE sand, on hard Grenville loam and on rigid
    ground: the belt flattens least on the soft soil (rigid operating mode: the soil yields before the
    inflated carcass), more on the hard soil, most on rigid ground (elastic mode), while the sinkage
    orders the other way. No mode switch exists in the code: the flattening is the structure's
    response to the soil pressure the law returns."""
    res = {}
    for name in ("soft_lete_t18", "hard_grenville_loam_t18"):
        tire = SoilTire(LTX)
        rec = _settle(tire, _grid(0.02, load_soil(name), length=2.0))
        res[name] = (_flattening(tire), rec["sinkage"][-1])
    tire = HsstmTire(LTX)
    _settle(tire, GroundShape.flat(0.0))
    flat_rigid = _flattening(tire)
    (f_soft, z_soft), (f_hard, z_hard) = res["soft_lete_t18"], res["hard_grenville_loam_t18"]
    assert f_soft < 0.9 * f_hard < 0.9 * flat_rigid
    assert z_soft > 1.5 * z_hard


@pytest.mark.slow
def test_stiff_flexible_tire_approaches_the_rigid_wheel():
    """The LTX with 10x stiffer sidewalls and bending and 4x the inflation pressure (belt flattening
    under 2 mm against 48 mm of sinkage) rolling at 20 % slip on loose sand under 4 kN, against the
    rigid wheel of the same radius and tread width carrying 4 kN plus the belt weight (the soil
    carries both under the tire): steady sinkage within 4 % and drawbar pull within 4 %. The
    remaining difference is the residual compliance and vibration of the belt and the shear
    displacement convention (see test_ring_of_tips_reproduces_the_rigid_wheel)."""
    p = load_tire(LTX)
    p = p.replace(k_sr=10 * p.k_sr, k_st=10 * p.k_st, k_sl=10 * p.k_sl, ei=10 * p.ei,
                  pressure=4 * p.pressure, reference_pressure=4 * p.reference_pressure)
    tire = SoilTire(p)
    flex = _roll(tire, _grid(0.02), p.unloaded_radius, 0.2)
    assert _flattening(tire) < 0.002
    rigid = _roll(RigidWheel(RigidWheelParams(p.unloaded_radius, p.belt_width)), _grid(0.02),
                  p.unloaded_radius, 0.2, load=W + p.belt_mass * p.gravity)
    assert flex["sinkage"] == pytest.approx(rigid["sinkage"], rel=0.04)
    assert flex["Fx"] == pytest.approx(rigid["Fx"], rel=0.04)


def test_state_round_trip_continues_identically(tmp_path):
    """Tire state (structure + law memory) and terrain state saved after 0.1 s of rolling, restored
    into a fresh tire and terrain: the next 30 steps give the same spindle forces (to rounding)."""
    from hsstm_mj.coupling.interface import WheelState
    p = load_tire(LTX)
    r0 = p.unloaded_radius

    def wheel(k):
        t = k * 1e-3
        om = 1.0 / (r0 * 0.9)
        c, s = np.cos(om * t), np.sin(om * t)
        return WheelState(np.array([t, 0.0, r0 - 0.04]), np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
                          np.array([1.0, 0.0, 0.0]), np.array([0.0, om, 0.0]), t)

    tire, grid = SoilTire(p), _grid(0.02, length=2.0)
    tire.reset(wheel(0), grid)
    for k in range(100):
        tire.step(wheel(k), grid, 1e-3)
    state = tire.get_state()
    grid.save_state(tmp_path / "terrain.npz")
    first = [tire.step(wheel(k), grid, 1e-3).force_world for k in range(100, 130)]
    tire2, grid2 = SoilTire(p), _grid(0.02, length=2.0)
    grid2.load_state(tmp_path / "terrain.npz")
    tire2.set_state(state)
    second = [tire2.step(wheel(k), grid2, 1e-3).force_world for k in range(100, 130)]
    np.testing.assert_allclose(second, first, rtol=1e-9, atol=1e-6)
    assert np.linalg.norm(first[-1]) > 1000.0


def test_every_step_marks_the_terrain_changed():
    """Viewer and video mirror the terrain into MuJoCo's hfield when its change counter moves
    (``HFieldMirror.sync``): the SoilTire writes node states every step, so every step must move it
    (the rut is then redrawn as the tire passes, not only when new tiles are allocated)."""
    from hsstm_mj.coupling.interface import WheelState
    p = load_tire(LTX)
    r0 = p.unloaded_radius
    tire, grid = SoilTire(p), _grid(0.02, length=2.0)
    tire.reset(WheelState(np.array([0.0, 0.0, r0 - 0.03]), np.eye(3), np.zeros(3), np.zeros(3),
                          0.0), grid)
    h0 = grid.height(np.array([0.0]), np.array([0.0]))[0]
    v0 = grid.version
    for k in range(40):
        tire.step(WheelState(np.array([0.0, 0.0, r0 - 0.03]), np.eye(3), np.zeros(3), np.zeros(3),
                             k * 1e-3), grid, 1e-3)
        assert grid.version == v0 + k + 1
    assert grid.height(np.array([0.0]), np.array([0.0]))[0] < h0 - 1e-3    # a rut under the tire
