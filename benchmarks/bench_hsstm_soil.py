"""Benchmarks of the HSSTM flexible tire on deformable soil (for ``hsstm bench``).

:func:`cases` returns ``(name, callable)`` pairs; each callable returns a dict of measured numbers:

- ``ltx_on_soil_2cm``: real-time factor (CPU time / simulated time) of the Michelin LTX 235/85R16 at
  its default discretisation (60 x 5 masses, 2 x 2 tips each) rolling at 1 m/s and 10 % slip on
  loose sand, 2 cm grid, 1 ms steps, through :meth:`SoilTire.step` on the single-wheel rig (no
  MuJoCo). Target <= 0.5. With the share of the step spent in the soil contact law (the law timed
  alone on the step's own tips, times the substeps), in the structure's own grid queries (tip and
  mass gaps, :func:`~hsstm_mj.tire.ground_shapes.ground_query_points`), in the rest of the
  compiled step (the structure: the compiled ``advance`` timed in the run, minus the two) and in
  Python (rig, model, output), and the same tire on rigid ground for scale.
- ``scaling_masses``: rtf and law time per step for 60 x 5, 120 x 5 and 60 x 9 masses (the
  substep count follows the structure's stiffness / mass ratio).
- ``scaling_terrain_extent``: rtf on a 6 m x 1 m, a 600 m x 40 m and a 6 km x 40 m terrain (2 cm):
  the cost follows the contact patch, not the extent.
- ``ltx_mujoco_rig_2cm``: the same tire, soil, load, speed and slip in the MuJoCo single-wheel rig
  (``rig_hsstm_basic`` with loose sand: carriage, load and toe/camber joints, wheel-speed servo,
  the coupling between ``mj_step1`` and ``mj_step2``, the controllers, the logging and the HSSTM
  pass monitor): CPU rtf of the whole pass (model build and end-of-pass outputs included) and wall
  rtf of its time stepping alone, with the rig's compiled loop (:mod:`hsstm_mj.rigs.hsstm_rig_fast`,
  the default) and with the Python path (the same numbers, ``same_drawbar_pull``).
- ``flat_track_lugre_205``: the 205/60R15 with the LuGre brush in the MuJoCo flat-track rig on
  rigid ground, compiled loop and Python path.

Times are best-of CPU times (this machine is shared). Run directly
(``python benchmarks/bench_hsstm_soil.py [--quick]``) for a report.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from numba import njit

from hsstm_mj.bench.harness import quick, step_and_call_cpu
from hsstm_mj.soil import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.ground_shapes import GroundShape, ground_query_points, resolve_ground
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.params import load_tire
from hsstm_mj.tire.rig import WheelRig
from hsstm_mj.tire.soil_contact import SoilTire

LTX = "michelin_ltx_235_85r16"
LOAD = 4000.0
SPEED = 1.0
SLIP = 0.1
DT = 1e-3
RIG_MASS = 50.0


def _rig(tire, ground, params):
    r0 = params.unloaded_radius
    rig = WheelRig(tire, ground, speed=SPEED, z0=r0 - 0.03, omega0=SPEED / (r0 * (1 - SLIP)),
                   load_n=LOAD - RIG_MASS * 9.81, wheel_mass=RIG_MASS, damping=6000.0,
                   spin_inertia=None)
    rig.reset()
    return rig


def _sand_grid(length_x=6.0, length_y=1.0, spacing=0.02):
    return TerrainGrid(GridSpec(-1.0, -0.5 * length_y, length_x, length_y, spacing),
                       load_soil("loose_sand_t10"))


def _cpu_per_step(rig, n_steps):
    t0 = time.process_time()
    for _ in range(n_steps):
        rig.step(DT)
    return (time.process_time() - t0) / n_steps


@njit
def _law_loop(n, tips, rows, state, lpar, gcode, gpar, terrain, dt, out):
    for _ in range(n):
        sc.soil_tip_contact(tips, rows, state, lpar, gcode, gpar, terrain, dt, out)


def _law_time(tire, terrain, reps):
    """CPU time of one law call on the tire's current tips (copies: the run is not disturbed)."""
    n = int(np.count_nonzero(tire.cand)) * tire.layout.n_tip
    tips = tire._tips[:n].copy()
    rows = tire._rows[:n].copy()
    state = tire.tip_state.copy()
    lpar = tire.lpar.copy()
    out = np.zeros((n, tire._out.shape[1]))
    gcode, gpar, arr = resolve_ground(terrain)
    h = DT / tire.substeps(DT)
    _law_loop(1, tips, rows, state, lpar, gcode, gpar, arr, h, out)
    best = float("inf")
    for _ in range(reps):
        t0 = time.process_time()
        _law_loop(200, tips, rows, state, lpar, gcode, gpar, arr, h, out)
        best = min(best, (time.process_time() - t0) / 200)
    return best, n


@njit
def _query_loop(n, gcode, gpar, terrain, pts, m, out):
    for _ in range(n):
        ground_query_points(gcode, gpar, terrain, pts, m, out)


def _query_time(tire, terrain, reps):
    """CPU time of the structure's grid queries in one step: the tips' gaps every substep and the
    masses' gaps for the candidate selection once (the structure's ground_query_points)."""
    gcode, gpar, arr = resolve_ground(terrain)
    n = int(np.count_nonzero(tire.cand)) * tire.layout.n_tip
    tips = np.ascontiguousarray(tire._tips[:n, 0:3])
    masses = np.ascontiguousarray(tire.x)
    out = np.zeros((max(n, len(masses)), 4))
    _query_loop(1, gcode, gpar, arr, tips, n, out)
    best_t = best_m = float("inf")
    for _ in range(reps):
        t0 = time.process_time()
        _query_loop(200, gcode, gpar, arr, tips, n, out)
        best_t = min(best_t, (time.process_time() - t0) / 200)
        t0 = time.process_time()
        _query_loop(200, gcode, gpar, arr, masses, len(masses), out)
        best_m = min(best_m, (time.process_time() - t0) / 200)
    return best_t * tire.substeps(DT) + best_m


def _soil_run(params, terrain, settle, measure, reps=3):
    tire = SoilTire(params)
    rig = _rig(tire, terrain, params)
    for _ in range(settle):
        rig.step(DT)
    step, adv = step_and_call_cpu(lambda: rig.step(DT), measure, reps, sk, "advance")
    law, n_tips = _law_time(tire, terrain, reps)
    nsub = tire.substeps(DT)
    query = _query_time(tire, terrain, reps)
    n_mass = tire.layout.n_mass
    return {"rtf": step / DT, "us_per_step": step * 1e6, "substeps": nsub,
            "law_us_per_call": law * 1e6, "law_share": law * nsub / step,
            "structure_grid_query_share": query / step,
            "structure_share": (adv - law * nsub - query) / step,
            "python_share": (step - adv) / step,
            "structure_ns_per_mass_substep": (adv - law * nsub - query) / (nsub * n_mass) * 1e9,
            "candidate_tips": n_tips, "contact_nodes": float(tire.lpar[sc.D_NODES]),
            "sinkage_m": float(tire.lpar[sc.D_SINK])}


def ltx_on_soil_2cm() -> dict:
    settle, measure = (300, 200) if quick() else (500, 500)
    p = load_tire(LTX)
    res = _soil_run(p, _sand_grid(), settle, measure)
    tire = HsstmTire(p)
    rig = _rig(tire, GroundShape.flat(0.0), p)
    for _ in range(200):
        rig.step(DT)
    res["rtf_rigid_ground"] = min(_cpu_per_step(rig, measure) for _ in range(3)) / DT
    res["target_rtf"] = 0.5
    return res


def scaling_masses() -> dict:
    settle, measure = (250, 100) if quick() else (400, 300)
    p = load_tire(LTX)
    out = {}
    for ns, ne in ((60, 5), (120, 5), (60, 9)):
        r = _soil_run(p.replace(n_seg=ns, n_elm=ne, n_elm_ref=ne), _sand_grid(), settle, measure,
                      reps=2)
        key = f"{ns}x{ne}"
        out[f"rtf_{key}"] = r["rtf"]
        out[f"substeps_{key}"] = r["substeps"]
        out[f"law_us_per_step_{key}"] = r["law_us_per_call"] * r["substeps"]
        out[f"law_share_{key}"] = r["law_share"]
    return out


def scaling_terrain_extent() -> dict:
    settle, measure = (250, 100) if quick() else (400, 300)
    p = load_tire(LTX)
    out = {}
    for name, lx, ly in (("6m", 6.0, 1.0), ("600m", 600.0, 40.0), ("6km", 6000.0, 40.0)):
        grid = _sand_grid(lx, ly)
        r = _soil_run(p, grid, settle, measure, reps=2)
        out[f"rtf_{name}"] = r["rtf"]
        out[f"allocated_MB_{name}"] = grid.nbytes_allocated / 1e6
    return out


def _mujoco_rig_pass(sets: list[str], compiled: bool) -> dict:
    from hsstm_mj.rigs import hsstm_rig_fast
    from hsstm_mj.run import prepare
    hsstm_rig_fast.ENABLED = compiled
    try:
        prepare("rig_hsstm_basic", sets + ["passes.distance_m=0.05"])._run_pass(0)  # compile/load
        best = None
        for _ in range(2 if quick() else 3):
            sc = prepare("rig_hsstm_basic", sets)
            t0 = time.thread_time()
            res = sc._run_pass(0)
            cpu = time.thread_time() - t0
            sim = res.metrics["sim_time_s"]
            if best is None or cpu / sim < best["rtf"]:
                best = {"rtf": cpu / sim, "rtf_wall_stepping": res.stepping_wall_s / sim,
                        "simulated_s": sim, "sinkage_m": res.metrics["sinkage_m"],
                        "drawbar_pull_n": res.metrics["drawbar_pull_n"]}
    finally:
        hsstm_rig_fast.ENABLED = True
    return best


def ltx_mujoco_rig_2cm() -> dict:
    sets = ['soil.name="loose_sand_t10"', f"slip.value={SLIP}", f"rig.load_n={LOAD}",
            f"rig.speed_m_per_s={SPEED}", "rig.settle_s=0.3", "rig.accel_s=0.3",
            f"passes.distance_m={0.6 if quick() else 2.0}"]
    best = _mujoco_rig_pass(sets, compiled=True)
    python = _mujoco_rig_pass(sets, compiled=False)
    best["python_path_rtf"] = python["rtf"]
    best["python_over_compiled"] = python["rtf"] / best["rtf"]
    best["same_drawbar_pull"] = float(python["drawbar_pull_n"] == best["drawbar_pull_n"])
    best["target_rtf"] = 0.5
    return best


def flat_track_lugre_205() -> dict:
    """The 205/60R15 with the LuGre brush in the MuJoCo flat-track rig on rigid ground
    (``flat_track_hsstm_slip`` at 4 kN, the slip ramp over a shorter run): CPU rtf of the pass
    with the compiled loop and with the Python path."""
    from hsstm_mj.rigs import hsstm_rig_fast
    from hsstm_mj.run import prepare

    def case(distance):
        sets = ["series.loads_n=[4000.0]", f"passes.distance_m={distance}", "scenario.plots=false"]
        return prepare("flat_track_hsstm_slip", sets).cases[0][1]

    out = {}
    for compiled in (True, False):
        hsstm_rig_fast.ENABLED = compiled
        try:
            case(0.2)._run_pass(0)                                   # compile / load
            best = float("inf")
            for _ in range(2 if quick() else 3):
                sc = case(2.0 if quick() else 6.0)
                t0 = time.thread_time()
                res = sc._run_pass(0)
                best = min(best, (time.thread_time() - t0) / res.metrics["sim_time_s"])
        finally:
            hsstm_rig_fast.ENABLED = True
        out["rtf" if compiled else "python_path_rtf"] = best
    out["python_over_compiled"] = out["python_path_rtf"] / out["rtf"]
    return out


def cases():
    return [("ltx_on_soil_2cm", ltx_on_soil_2cm), ("scaling_masses", scaling_masses),
            ("scaling_terrain_extent", scaling_terrain_extent),
            ("ltx_mujoco_rig_2cm", ltx_mujoco_rig_2cm),
            ("flat_track_lugre_205", flat_track_lugre_205)]


if __name__ == "__main__":
    import os
    if "--quick" in sys.argv:
        os.environ["HSSTM_BENCH_QUICK"] = "1"
    for name, func in cases():
        print(name, {k: (round(v, 4) if isinstance(v, float) else v) for k, v in func().items()},
              flush=True)
