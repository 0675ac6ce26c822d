"""Benchmarks of the HSSTM lumped-mass tire structure (for ``hsstm bench``).

:func:`cases` returns ``(name, callable)`` pairs; each callable returns a dict of measured numbers:

- ``ns_per_mass_substep``: cost of one substep per lumped mass: the CPU time of the compiled step
  (:func:`hsstm_mj.tire.structure_numba.advance`, one call per 1 ms step, its fixed per-call cost
  included) over ``substeps x masses``, measured while the LTX at 60 x 5 masses (full element set +
  tread contact) rolls on rigid ground. Target <= 100 ns. For the default (implicit
  circumferential) treatment, the fully explicit one (with the substep each needs: the measurement
  behind the implicit-circumferential decision) and the LuGre brush. With the share of each kernel
  (the kernels timed alone on the state of the run) and of the Python side of the rig step.
- ``rtf_ltx_rolling``: real-time factor (CPU time / simulated time; the wall-clock ratio too) of
  the LTX at the default discretisation rolling freely on rigid ground through
  :meth:`HsstmTire.step` at 1 ms steps (single-wheel rig, no MuJoCo), with the rigid bristle law
  and with the LuGre brush. Target <= 0.25.
- ``rtf_ltx_mujoco_rig``: the same rolling in the MuJoCo single-wheel rig through its compiled
  loop (:mod:`hsstm_mj.rigs.hsstm_rig_fast`: no Python per step), bristle law and LuGre brush.
- ``dissertation_timing_case``: the dissertation's 8.2 case, free rolling on rigid ground for 10 s
  simulated with 600 masses (1800 DOF, 120 x 5); CPU time (``--quick``: 1 s simulated, x 10).
- ``force_kernel_speedup``: the numba force kernel against its NumPy reference, same state.

Times are best-of CPU times (``time.process_time``: the machine is shared). Run directly
(``python benchmarks/bench_tire.py [--quick]``) for a report.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from numba import njit

from hsstm_mj.bench.harness import quick, step_and_call_cpu
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire import structure_reference as sr
from hsstm_mj.tire.ground_shapes import GroundShape, ground_query_points
from hsstm_mj.tire.model import HsstmTire
from hsstm_mj.tire.params import load_tire
from hsstm_mj.tire.rig import WheelRig, free_rolling_omega
from hsstm_mj.tire.structure import lateral_factor

SPEED = 10.0
LOAD = 5000.0
DT = 1e-3
LTX = "michelin_ltx_235_85r16"


def best_cpu(func, repeats: int = 5, number: int = 1) -> float:
    """Best CPU time (``time.process_time``: excludes time the shared machine gave to others) of
    ``number`` calls over ``repeats`` repetitions, per call [s]."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(number):
            func()
        best = min(best, (time.process_time() - t0) / number)
    return best


def _rolling_rig(params, load=LOAD, law=None):
    import hsstm_mj.tread.lugre_numba  # noqa: F401  (registers the "lugre" law)
    tire = HsstmTire(params, contact_law=law)
    defl = load / 2.9e5
    rig = WheelRig(tire, GroundShape.flat(0.0), speed=SPEED, z0=params.unloaded_radius - defl,
                   omega0=free_rolling_omega(params, SPEED, defl), load_n=load, wheel_mass=30.0,
                   spin_inertia=1.2, damping=3000.0)
    rig.reset()
    return tire, rig


@njit
def _loop_stiff(n, x, v, x0, v0, h, theta, LI, LF, cth, sth, ylat, c, R, vc, w, latfac, beltfac,
                imp, Rm, et, er):
    for _ in range(n):
        x[:] = x0
        v[:] = v0
        sk.implicit_stiff(x, v, h, theta, LI, LF, cth, sth, ylat, c, R, vc, w, latfac, beltfac,
                          imp, Rm, et, er)


@njit
def _loop_restore(n, x, v, x0, v0):
    for _ in range(n):
        x[:] = x0
        v[:] = v0


@njit
def _loop_forces(n, x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er, wr):
    for _ in range(n):
        sk.explicit_forces(x, v, f, nrm, imp, LI, LF, tab, cth, sth, ylat, c, R, vc, w, et, er,
                           LI[sk.I_EXPLICIT] != 0, wr)


@njit
def _loop_tips(n, x, v, nrm, LI, LF, tip_off, cand, w, tips, rows, owner):
    m = 0
    for _ in range(n):
        m = sk.tip_kinematics(x, v, nrm, LI, LF, tip_off, cand, w, tips, rows, owner)
    return m


@njit
def _loop_query(n, gcode, gpar, terrain, pts, m, out):
    for _ in range(n):
        ground_query_points(gcode, gpar, terrain, pts, m, out)


@njit
def _loop_law(n, law_addr, m, tips, rows, state, lpar, gcode, gpar, terrain, h, out):
    law = sk._law_from_address(law_addr)
    for _ in range(n):
        law(tips[:m], rows[:m], state, lpar, gcode, gpar, terrain, h, out[:m])


def kernel_times(tire, rig, repeats: int = 9, number: int = 100) -> dict:
    """CPU time per substep of each kernel of the step, timed alone on copies of the tire's current
    state (the run is not disturbed): implicit stiff part, explicit element forces, tip kinematics,
    ground query of the tips, contact law."""
    lay = tire.layout
    w = rig.wheel_state()
    gcode, gpar, tarr = tire._ground(w, rig.ground)
    c = np.ascontiguousarray(w.position, float)
    R = np.ascontiguousarray(w.rotation, float)
    vc = np.ascontiguousarray(w.velocity, float)
    om = np.ascontiguousarray(w.angular_velocity, float)
    nsub = tire.substeps(DT)
    h = DT / nsub
    x0, v0 = tire.x.copy(), tire.v.copy()
    x, v = x0.copy(), v0.copy()
    ns, ne, n = lay.n_seg, lay.n_elm, lay.n_mass
    latfac = lateral_factor(lay, h)

    def timed(func, *args):
        func(1, *args)
        return best_cpu(lambda: func(number, *args), repeats) / number

    t = {}
    restore = timed(_loop_restore, x, v, x0, v0)
    if not lay.LI[sk.I_EXPLICIT]:
        beltfac = np.empty((sk.N_BELT_FACTOR, ne))
        sk.belt_factor(lay.LF, ne, h, lay.LF[sk.F_THETA], beltfac)
        t["implicit_stiff"] = max(timed(_loop_stiff, x, v, x0, v0, h, lay.LF[sk.F_THETA], lay.LI,
                                        lay.LF, lay.cth, lay.sth, lay.ylat, c, R, vc, om, latfac,
                                        beltfac, tire._imp, np.empty((3, 3)), np.empty((ns, 3)),
                                        np.empty((ns, 3)))
                                  - restore, 0.0)
    x[:] = x0
    v[:] = v0
    f = np.empty((n, 3))
    nrm = tire.nrm.copy()
    t["explicit_forces"] = timed(_loop_forces, x, v, f, nrm, tire._imp, lay.LI, lay.LF,
                                 lay.tab, lay.cth, lay.sth, lay.ylat, c, R, vc, om,
                                 np.empty((ns, 3)), np.empty((ns, 3)), np.empty(6))
    cand = tire.cand.copy()
    tips = np.zeros_like(tire._tips)
    rows = np.zeros_like(tire._rows)
    owner = np.zeros_like(tire._owner)
    args = (x, v, nrm, lay.LI, lay.LF, lay.tip_off, cand, om, tips, rows, owner)
    t["tip_kinematics"] = timed(_loop_tips, *args)
    m = _loop_tips(1, *args)
    gq = np.empty((max(m, 1), 4))
    t["ground_query"] = timed(_loop_query, gcode, gpar, tarr, tips, m, gq)
    for a in range(m):
        tips[a, sk.T_GAP:sk.T_GAP + 4] = gq[a]
    state = tire.tip_state.copy()
    lpar = tire.lpar.copy()
    out = np.zeros_like(tire._out)
    t["contact_law"] = timed(_loop_law, tire._law_addr, m, tips, rows, state, lpar, gcode, gpar,
                             tarr, h, out)
    t["active_tips"] = m
    return t


def _per_substep(params, law=None) -> dict:
    tire, rig = _rolling_rig(params, law=law)
    for _ in range(150):
        rig.step(DT)
    lay = tire.layout
    nsub = tire.substeps(DT)
    steps, reps = (100, 10) if quick() else (200, 10)
    step, adv = step_and_call_cpu(lambda: rig.step(DT), steps, reps, sk, "advance")
    kt = kernel_times(tire, rig)
    out = {"ns_per_mass_substep": adv / (nsub * lay.n_mass) * 1e9, "substep_s": DT / nsub,
           "substeps_per_ms": nsub, "active_tips": kt.pop("active_tips"), "n_mass": lay.n_mass,
           "advance_us_per_step": adv * 1e6, "rig_step_us": step * 1e6}
    for k, val in kt.items():
        out[f"share_{k}"] = val * nsub / step
    out["share_rest_of_advance"] = (adv - sum(kt.values()) * nsub) / step
    out["share_python_step"] = (step - adv) / step
    return out


def ns_per_mass_substep() -> dict:
    p = load_tire(LTX)
    imp = _per_substep(p)
    exp = _per_substep(p.replace(circumferential="explicit"))
    lug = _per_substep(p, law="lugre")
    out = {f"implicit.{k}": v for k, v in imp.items()}
    out.update({f"explicit.{k}": v for k, v in exp.items()
                if not k.startswith("share") or k == "share_python_step"})
    out.update({f"lugre.{k}": v for k, v in lug.items()})
    out["explicit_over_implicit_cost_per_ms"] = (exp["advance_us_per_step"]
                                                 / imp["advance_us_per_step"])
    out["target_ns"] = 100.0
    return out


def _rtf(params, sim_s: float, law=None) -> dict:
    tire, rig = _rolling_rig(params, law=law)
    for _ in range(50):
        rig.step(DT)
    n = int(round(sim_s / DT))
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(n):
        rig.step(DT)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return {"rtf": cpu / sim_s, "rtf_wall": wall / sim_s, "cpu_s": cpu, "simulated_s": sim_s,
            "n_mass": tire.layout.n_mass, "substeps_per_ms": tire.substeps(DT)}


def rtf_ltx_rolling() -> dict:
    sim = 0.3 if quick() else 1.0
    p = load_tire(LTX)
    out = _rtf(p, sim)
    out["rtf_lugre"] = _rtf(p, sim, law="lugre")["rtf"]
    out["target_rtf"] = 0.25
    return out


def rtf_ltx_mujoco_rig() -> dict:
    """The ``rtf_ltx_rolling`` case (LTX, free rolling at 10 m/s under 5 kN, rigid flat ground) in
    the MuJoCo single-wheel rig (``rig_hsstm_basic`` on rigid ground, spindle free) through the
    rig's compiled loop: CPU rtf of the pass (model build and end-of-pass outputs included) and
    the wall rtf of its time stepping, for the bristle law and the LuGre brush."""
    from hsstm_mj.run import prepare
    dist = 6.0 if quick() else 20.0
    base = ["terrain.deformable=false", f"rig.load_n={LOAD}", f"rig.speed_m_per_s={SPEED}",
            'slip.control="free"', "rig.settle_s=0.2", "rig.accel_s=0.3", "scenario.plots=false"]
    out = {}
    for tag, law in (("", []), ("lugre_", ['wheel.contact_law="lugre"'])):
        prepare("rig_hsstm_basic", base + law + ["passes.distance_m=0.2"])._run_pass(0)   # load
        best = None
        for _ in range(2 if quick() else 3):
            sc = prepare("rig_hsstm_basic", base + law + [f"passes.distance_m={dist}"])
            t0 = time.thread_time()
            res = sc._run_pass(0)
            cpu = time.thread_time() - t0
            sim = res.metrics["sim_time_s"]
            if best is None or cpu / sim < best[0]:
                best = (cpu / sim, res.stepping_wall_s / sim)
        out[f"{tag}rtf"], out[f"{tag}rtf_wall_stepping"] = best
    out["simulated_s"] = sim
    out["target_rtf"] = 0.25
    return out


def dissertation_timing_case() -> dict:
    p = load_tire(LTX).replace(n_seg=120, n_elm=5)
    sim = 1.0 if quick() else 10.0
    r = _rtf(p, sim)
    r["cpu_for_10s_s"] = r["cpu_s"] * 10.0 / sim
    r["dof"] = 3 * r["n_mass"]
    return r


def force_kernel_speedup() -> dict:
    p = load_tire(LTX)
    tire = HsstmTire(p)
    lay = tire.layout
    rng = np.random.default_rng(1)
    c = np.array([0.0, 0.0, 0.4])
    R = np.eye(3)
    x = lay.world_positions(c, R) + rng.normal(size=(lay.n_mass, 3)) * 1e-3
    v = rng.normal(size=x.shape)
    vc = np.zeros(3)
    w = np.array([0.0, 25.0, 0.0])
    f = np.zeros_like(x)
    nrm = np.zeros_like(x)
    ch = sk.work_planes(lay.LI, lay.ylat)
    et = np.zeros((lay.n_seg, 3))
    er = np.zeros((lay.n_seg, 3))
    wr = np.zeros(6)

    def nb():
        sk.explicit_forces(x, v, f, nrm, ch, lay.LI, lay.LF, lay.tab, lay.cth, lay.sth, lay.ylat,
                           c, R, vc, w, et, er, True, wr)

    def ref():
        sr.forces(lay, x, v, c, R, vc, w, include_axial=True)

    reps = 3 if quick() else 7
    t_nb = best_cpu(nb, reps, 50)
    t_ref = best_cpu(ref, reps, 3)
    return {"numba_us": t_nb * 1e6, "numpy_us": t_ref * 1e6, "speedup_vs_numpy": t_ref / t_nb,
            "numba_ns_per_mass": t_nb / lay.n_mass * 1e9}


def cases():
    return [("ns_per_mass_substep", ns_per_mass_substep), ("rtf_ltx_rolling", rtf_ltx_rolling),
            ("rtf_ltx_mujoco_rig", rtf_ltx_mujoco_rig),
            ("dissertation_timing_case", dissertation_timing_case),
            ("force_kernel_speedup", force_kernel_speedup)]


def main(argv=None) -> int:
    import os
    argv = sys.argv[1:] if argv is None else argv
    if "--quick" in argv:
        os.environ["HSSTM_BENCH_QUICK"] = "1"
    for name, func in cases():
        res = func()
        print(f"[{name}]")
        for k, val in res.items():
            print(f"  {k:44s} {val:.4g}" if isinstance(val, float) else f"  {k:44s} {val}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
