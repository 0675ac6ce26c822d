"""Single-wheel rig with the rigid wheel: real-time factor and where a step's time goes; the Magic
Formula tyre on the flat track (``rig.mf_flat_track``: compiled loop against the Python path).

``hsstm bench rig``. Each case runs the same pass of ``rig_rigid_basic`` three times (two with
``--quick``) on each of two paths, alternating, in one process: the compiled fast path
(:mod:`hsstm_mj.rigs.single_wheel_fast`, the default) and the general Python coupling path
(``speedup_vs_python_path`` is the ratio of the best passes; both give the same numbers). Times
are CPU time of this thread (``time.thread_time``), which the other jobs on a shared machine
disturb much less than wall time, but not at all: on a shared host the same pass varies by up
to 1.7x within minutes, so ``rtf`` is the best pass and ``rtf_worst_pass`` the worst.

Shares of the fast path's step (they add up to 1):

- ``share_mujoco``: ``mj_step1`` + ``mj_step2`` (timed in a compiled loop on the rig's model);
- ``share_contact_geometry``, ``share_soil_law_and_grid_update``, ``share_shear_and_wrench``: the
  contact kernel, timed in a replay (it runs inside the compiled loop, which has no timers): the
  kernel driven along a fresh strip at the pass's steady sinkage, slip and speed (its cost per node
  times the rig's contact nodes), once whole and once cut short at each ``# -- stage:`` marker of
  :func:`hsstm_mj.wheel.rigid_numba.rigid_wheel_step` (geometry = node search and cylinder
  intersection; soil law and grid update = ``z^n`` and the multi-pass pressure law with the node's
  history and the node-state writes; shear and wrench = the loaded nodes' rows and patch
  extremes, radial normal, shear bins, shear law, damping, force and moment sums, and releasing
  the nodes the wheel left);
- ``share_rest``: wheel state, tire-output frames, COM wrench, controllers, logging and the Python
  glue (tile allocation), i.e. the remainder.
"""
from __future__ import annotations

import importlib.util
import inspect
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from hsstm_mj.bench.harness import quick
from hsstm_mj.coupling import mujoco_numba as mjn
from hsstm_mj.rigs import single_wheel_fast
from hsstm_mj.run import prepare
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.wheel import rigid_numba

#: cut of the kernel at each stage marker: after the geometry pass it returns, inside the law pass
#: it skips what follows the node-state writes (so no node reaches the shear and wrench passes)
STAGE_CUTS = (("# -- stage: soil law", "return 0"), ("# -- stage: shear", "continue"))


@njit  # not cached: the bench harness loads this file under a generated module name
def _mujoco_steps(m_ptr, d_ptr, n):
    for _ in range(n):
        mjn.mj_step1(m_ptr, d_ptr)
        mjn.mj_step2(m_ptr, d_ptr)


def _run_pass(name: str, sets: list[str], fast: bool):
    """One pass on the fast or the Python path; returns (result, scenario, CPU seconds)."""
    sc = prepare(name, sets)
    single_wheel_fast.ENABLED = fast
    try:
        t0 = time.thread_time()
        res = sc._run_pass(0)
        cpu = time.thread_time() - t0
    finally:
        single_wheel_fast.ENABLED = True
    return res, sc, cpu


def _stage_kernels(tmp: Path):
    """The kernel cut short after the contact geometry, after the soil law and node state:
    ``[geometry, law, full]`` (uncached copies of the module source cut at the stage markers,
    written to the directory ``tmp``)."""
    src = inspect.getsource(rigid_numba).replace("cache=True", "cache=False")
    out = []
    for k, (marker, cut) in enumerate(STAGE_CUTS):
        lines = src.splitlines(keepends=True)
        at = [i for i, ln in enumerate(lines) if marker in ln]
        if len(at) != 1:
            raise RuntimeError(f"stage marker {marker!r} not found once in rigid_numba.py")
        indent = lines[at[0]][:len(lines[at[0]]) - len(lines[at[0]].lstrip())]
        lines.insert(at[0] + 1, f"{indent}{cut}\n")
        path = tmp / f"bench_rig_stage{k}.py"
        path.write_text("".join(lines))
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = mod
        spec.loader.exec_module(mod)
        out.append(mod.rigid_wheel_step)
    out.append(rigid_numba.rigid_wheel_step)
    return out


def _replay_driver(kernel):
    @njit
    def drive(arr, soil, radius, width, sink, speed, slip, n_steps, nodes_a, nodes_b, field, out,
              wr, memo, iw, fw, rim_j, rim_stamp, rim_clock):
        dt = 0.001
        centre = np.zeros(3)
        axis = np.array([0.0, 1.0, 0.0])
        xaxis = np.zeros(3)
        vel = np.array([speed, 0.0, 0.0])
        omega = np.array([0.0, speed / (radius * (1.0 - slip)), 0.0])
        n_prev = 0
        b = width
        r_eq = math.sqrt(0.5 * width * width / math.pi)
        d_h = 4 * 0.5 * width * width / (2 * 1.5 * width)
        for k in range(n_steps):
            centre[0] = k * speed * dt
            centre[2] = radius - sink
            spin = omega[1] * k * dt  # the body's x axis turns with the wheel
            xaxis[0] = math.cos(spin)
            xaxis[2] = -math.sin(spin)
            if k % 2 == 0:
                n_prev = kernel(arr, soil, centre, axis, xaxis, vel, omega, radius, width, b, r_eq,
                                d_h, 0.0, dt, True, wr, nodes_a, max(n_prev, 0), nodes_b, False,
                                field, out, memo, iw, fw, rim_j, rim_stamp, rim_clock)
            else:
                n_prev = kernel(arr, soil, centre, axis, xaxis, vel, omega, radius, width, b, r_eq,
                                d_h, 0.0, dt, True, wr, nodes_b, max(n_prev, 0), nodes_a, False,
                                field, out, memo, iw, fw, rim_j, rim_stamp, rim_clock)
        return n_prev
    return drive


def _rim_bins(radius, width, spacing):
    """Empty rim shear bins ``(j, stamp, clock)`` as :meth:`RigidWheel.rim_bins` allocates them."""
    n_psi, n_lat = rigid_numba.rim_bin_counts(radius, width, spacing)
    return (np.zeros((n_psi, n_lat, 3)), np.full((n_psi, n_lat), -1, dtype=np.int64),
            np.zeros(2, dtype=np.int64))


def _replay_us(kernel, soil_name, spacing, radius, width, sink, speed, slip, n_steps, reps):
    """Best CPU time per step of ``kernel`` driven along a fresh strip [us] and the number of
    contact nodes at the end."""
    drive = _replay_driver(kernel)
    best = math.inf
    length = n_steps * speed * 1e-3 + 2 * radius + 1.0
    for r in range(reps + 1):  # the first run compiles
        ter = TerrainGrid(GridSpec(-radius - 0.5, -width - 0.2, length, 2 * width + 0.4, spacing),
                          load_soil(soil_name))
        ter.ensure_region(-radius - 0.5, length - radius - 0.5, -width - 0.2, width + 0.2)
        n_max = 200_000
        bufs = [np.zeros((n_max, 3), dtype=np.int64) for _ in range(2)]
        field = np.zeros((n_max, rigid_numba.N_FIELD))
        memo = np.full((256, 256, 2), np.nan)
        t0 = time.thread_time()
        nodes = drive(ter.arrays(), ter.soil_vector, radius, width, sink, speed, slip, n_steps, bufs[0],
              bufs[1], field, np.zeros(rigid_numba.N_OUT), np.zeros(rigid_numba.N_WR), memo,
              np.zeros((rigid_numba.N_IW, 40_000), dtype=np.int64),
              np.zeros((rigid_numba.N_FW, 40_000)), *_rim_bins(radius, width, spacing))
        if r:
            best = min(best, time.thread_time() - t0)
    return best / n_steps * 1e6, nodes


def _case(sets: list[str]) -> dict:
    name = "rig_rigid_basic"
    warm = ["passes.distance_m=0.01", "rig.settle_s=0.01", "rig.accel_s=0.01"]
    for fast in (True, False):  # load / compile both paths outside the timed runs
        _run_pass(name, sets + warm, fast)
    fast_cpu, slow_cpu = [], []
    for _ in range(PASS_REPEATS_QUICK if quick() else PASS_REPEATS):
        fast, sc, cpu = _run_pass(name, sets, True)
        fast_cpu.append(cpu)
        slow, _, cpu = _run_pass(name, sets, False)
        slow_cpu.append(cpu)
        for key in ("sinkage_m", "drawbar_pull_n", "torque_nm"):
            if fast.metrics[key] != slow.metrics[key]:
                raise RuntimeError(f"fast and Python paths differ in {key}")
    cpu_fast, cpu_slow = min(fast_cpu), min(slow_cpu)
    sim = fast.metrics["sim_time_s"]
    per_step = cpu_fast / round(sim / sc.model.opt.timestep)
    n_mj = 500 if quick() else 2000
    _mujoco_steps(sc.model._address, sc.data._address, 10)  # compile / load
    t0 = time.thread_time()
    _mujoco_steps(sc.model._address, sc.data._address, n_mj)
    mujoco_s = (time.thread_time() - t0) / n_mj
    w = sc.cfg["wheel"]
    nodes = float(np.mean(fast.channels["tire.contact_nodes"].values[-20:]))
    with tempfile.TemporaryDirectory(prefix="bench_rig_") as tmp:
        stages = [_replay_us(k, sc.cfg["soil"]["name"], sc.cfg["terrain"]["spacing_m"],
                             w["radius_m"], w["width_m"], fast.metrics["sinkage_m"],
                             sc.cfg["rig"]["speed_m_per_s"], fast.metrics["slip_terra"],
                             800 if quick() else 2000, 2 if quick() else 4)
                  for k in _stage_kernels(Path(tmp))]
    (geom, _), (law, _), (full, replay_nodes) = stages
    kernel_s = full * 1e-6 * nodes / replay_nodes  # the replay's cost per node, the rig's nodes
    share_kernel = kernel_s / per_step
    return {
        "rtf": cpu_fast / sim,
        "rtf_worst_pass": max(fast_cpu) / sim,
        "passes_timed": len(fast_cpu),
        "rtf_python_path": cpu_slow / sim,
        "speedup_vs_python_path": cpu_slow / cpu_fast,
        "us_per_step": per_step * 1e6,
        "share_mujoco": mujoco_s / per_step,
        "share_contact_geometry": share_kernel * geom / full,
        "share_soil_law_and_grid_update": share_kernel * (law - geom) / full,
        "share_shear_and_wrench": share_kernel * (full - law) / full,
        "share_rest": 1.0 - mujoco_s / per_step - share_kernel,
        "mujoco_us": mujoco_s * 1e6,
        "contact_kernel_us": kernel_s * 1e6,
        "contact_nodes": nodes,
        "kernel_ns_per_contact_node": full * 1e3 / replay_nodes,
        "sinkage_m": fast.metrics["sinkage_m"],
    }


#: identical passes timed per case (fast and Python path alternating); ``rtf`` is the best, as
#: in the other cases: the machine's other tenants only ever add time (``rtf_worst_pass`` shows
#: how much)
PASS_REPEATS = 3
PASS_REPEATS_QUICK = 2

BASE = ["slip.control=\"speed_servo\"", "rig.settle_s=0.5", "rig.accel_s=0.3"]


def rigid_wheel_1cm():
    """The 1245 x 305 mm wheel of rig_rigid_basic at 4 kN, 20 % slip, 1 cm grid, 1 ms step."""
    d = "1.0" if quick() else "2.0"
    return _case(BASE + [f"passes.distance_m={d}"])


def rigid_wheel_small_1cm():
    """A 0.6 m x 0.2 m wheel at 1.5 kN: the size of a planetary-rover or small UGV wheel."""
    d = "1.0" if quick() else "2.0"
    return _case(BASE + [f"passes.distance_m={d}", "wheel.radius_m=0.3", "wheel.width_m=0.2",
                         "rig.load_n=1500.0", "wheel.mass_kg=10.0"])


def rigid_wheel_2cm():
    """The rig_rigid_basic wheel on a 2 cm grid (the grid of Chrono's published SCM benchmark)."""
    d = "1.0" if quick() else "2.0"
    return _case(BASE + [f"passes.distance_m={d}", "terrain.spacing_m=0.02"])


def mf_flat_track() -> dict:
    """The Magic Formula tyre (TVD3 reference, 205/60R15) on the flat track, 4 kN, slip ramp
    (``flat_track_mf_slip``): CPU rtf of the pass on the rig's compiled Magic Formula loop
    (:mod:`hsstm_mj.rigs.mf_rig_fast`) and on the Python coupling path, and the largest channel
    difference between them relative to the channel's range."""
    from hsstm_mj.rigs import mf_rig_fast

    def case(distance):
        sets = ["series.loads_n=[4000.0]", f"passes.distance_m={distance}", "scenario.plots=false"]
        return prepare("flat_track_mf_slip", sets).cases[0][1]

    out, runs = {}, {}
    for compiled in (True, False):
        mf_rig_fast.ENABLED = compiled
        try:
            case(0.2)._run_pass(0)                                   # compile / load
            best = float("inf")
            for _ in range(2 if quick() else 3):
                t0 = time.thread_time()
                res = case(4.0 if quick() else 10.0)._run_pass(0)
                best = min(best, (time.thread_time() - t0) / res.metrics["sim_time_s"])
            runs[compiled] = res
        finally:
            mf_rig_fast.ENABLED = True
        out["rtf" if compiled else "python_path_rtf"] = best
    out["speedup_vs_python_path"] = out["python_path_rtf"] / out["rtf"]
    worst = 0.0
    for name, ch in runs[False].channels.items():
        a, b = runs[True].channels[name].values, ch.values
        ok = ~np.isnan(b)
        if ok.any():
            scale = max(float(np.max(np.abs(b[ok]))), 1e-30)
            worst = max(worst, float(np.max(np.abs(a[ok] - b[ok]))) / scale)
    out["max_channel_difference_rel"] = worst
    return out


def cases():
    return [("rigid_wheel_1cm", rigid_wheel_1cm), ("rigid_wheel_small_1cm", rigid_wheel_small_1cm),
            ("rigid_wheel_2cm", rigid_wheel_2cm), ("mf_flat_track", mf_flat_track)]
