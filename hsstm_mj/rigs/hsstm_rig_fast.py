"""Fast path of the single-wheel rig with the HSSTM tire: a pass's steps in one compiled loop.

:meth:`hsstm_mj.rigs.single_wheel.SingleWheelRigScenario._run_pass` steps MuJoCo from Python with
the tire coupling, the controllers, the logging and the pass monitor as Python code: about 90 us
per step on top of the tire's own compiled step (``docs/performance.md``, "HSSTM tire on soil").
For an :class:`~hsstm_mj.tire.model.HsstmTire` (rigid ground, any contact law) or a
:class:`~hsstm_mj.tire.soil_contact.SoilTire` (deformable terrain grid), with no observers, the
same steps run in :func:`hsstm_mj.rigs.hsstm_rig_numba.hsstm_rig_steps`, which gives the same
numbers bit for bit. This module prepares its arrays, allocates terrain tiles and takes the
monitor's belt samples when the loop asks, raises the Python path's errors, and hands the tire's
and the monitor's state back to their objects.
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.coupling import mujoco_numba
from hsstm_mj.errors import SimulationBlowUp
from hsstm_mj.rigs import hsstm_rig_numba as hk
from hsstm_mj.rigs import rig_control_numba as rc
from hsstm_mj.rigs import single_wheel_fast
from hsstm_mj.rigs.single_wheel_fast import controller_config
from hsstm_mj.terrain.grid import TerrainGrid
from hsstm_mj.tire import output_numba as on
from hsstm_mj.tire import soil_contact_numba as sc
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.ground_shapes import GROUND_GRID, GroundShape, flat_plane_of
from hsstm_mj.tire.model import _NO_GPAR, HsstmTire
from hsstm_mj.tire.soil_contact import SoilTire
from hsstm_mj.tread.relaxation import CHIRP_DURATIONS_S, CHIRP_FREQUENCIES_HZ

#: use the compiled loop whenever it applies (tests switch it off to compare with the Python path)
ENABLED = True


def eligible(scenario, tire) -> bool:
    """True if the pass can run in the compiled loop: an :class:`HsstmTire` (any contact law) or
    a :class:`SoilTire` on a :class:`~hsstm_mj.terrain.grid.TerrainGrid` (soil, rigid ground,
    grid roads) or a ground shape, no observers."""
    if not (ENABLED and mujoco_numba.AVAILABLE and not scenario.observers):
        return False
    if type(tire) is SoilTire:
        return isinstance(scenario.terrain, TerrainGrid)
    return type(tire) is HsstmTire and isinstance(scenario.terrain, (TerrainGrid, GroundShape))


def run_steps(scenario, k_pass: int, model, data, tire: HsstmTire, monitor, *, n_steps: int,
              dof: dict, act: dict, wheel_body: int, every: int, n_log: int, rec: np.ndarray,
              extra_rec: dict, W: float, m_vert: float, grav: float, kv: float, kp: float,
              ki: float, kd: float, r_w: float, v_set: float, t_settle: float, t_run: float,
              t_end: float, u_travel: tuple[float, float]) -> int:
    """Run the ``n_steps`` steps of pass ``k_pass`` (after ``TireCoupling.reset``).

    Fills ``rec`` (the ``_run_pass`` channels, one column per logged step) and ``extra_rec`` (the
    tire's extra channels), updates ``monitor`` (an :class:`HsstmPassMonitor` or ``None``) and
    returns the number of logged steps. ``coupling.outputs`` is not updated (nothing reads it
    after a pass).
    """
    terrain = scenario.terrain
    soil = type(tire) is SoilTire
    if soil and tire._bound_terrain is not terrain:
        raise RuntimeError("rig fast path: the SoilTire is not bound to the rig's terrain "
                           "(TireCoupling.reset binds it)")
    lay = tire.layout
    dt = model.opt.timestep
    nsub, latfac = tire.step_constants(dt)
    icfg, fcfg, fst, (slip_vals, toe_vals, cam_vals) = controller_config(
        scenario, model, data, n_icfg=hk.N_ICFG, n_fcfg=hk.N_FCFG, n_fst=hk.N_FST, dof=dof,
        act=act, wheel_body=wheel_body, every=every, n_log=n_log, W=W, m_vert=m_vert, grav=grav,
        kv=kv, kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set, t_settle=t_settle, t_run=t_run,
        t_end=t_end, u_travel=u_travel)
    icfg[hk.I_NSUB] = nsub
    icfg[hk.I_SOIL] = 1 if soil else 0
    icfg[hk.I_LEVEL] = 1 if tire._level_ground_frame else 0
    icfg[hk.I_NTIP] = lay.n_tip
    fcfg[hk.F_R0] = tire.params.unloaded_radius
    shape = terrain if isinstance(terrain, GroundShape) else flat_plane_of(terrain)
    if shape is not None:            # a ground shape, or the plane of a flat rigid grid (_ground)
        gcode, gpar, tarr = shape.code, shape.params, shape._dummy
        fcfg[hk.F_SPACING] = 1.0
    else:
        spec = terrain.spec
        gcode, gpar = GROUND_GRID, _NO_GPAR
        icfg[hk.I_GRID] = 1
        icfg[hk.I_TILE], icfg[hk.I_NX], icfg[hk.I_NY] = spec.tile_nodes, spec.nx, spec.ny
        fcfg[hk.F_X_MIN], fcfg[hk.F_Y_MIN] = spec.x_min_m, spec.y_min_m
        fcfg[hk.F_SPACING] = spec.spacing_m
        fcfg[hk.F_REACH] = tire.REGION_RADII * tire.params.unloaded_radius  # as _ground
    fst[hk.S_TIRE_TIME] = tire.time
    fst[hk.S_PWORK] = tire.pressure_work
    ist = np.zeros(hk.N_IST, dtype=np.int64)
    if monitor is not None:
        icfg[hk.I_MONITOR] = 1
        icfg[hk.I_MON_EVERY] = monitor.every
        fcfg[hk.F_MON_T_START], fcfg[hk.F_MON_PITCH] = monitor.t_start, monitor.pitch
        fst[hk.S_MON_PHI] = monitor.phi
        ist[hk.J_MON_K] = monitor.k
        mon = (monitor.loaded, monitor.last_phi, monitor.last_pos, monitor.acc)
    else:
        mon = (np.zeros(1, dtype=bool), np.zeros(1), np.zeros((1, 3)), np.zeros(1))
    names = hk.SOIL_EXTRA_NAMES if soil else hk.EXTRA_NAMES
    ext = np.full((len(names), n_log), np.nan)
    step_out = tire._step_out.copy()
    position, rotation = np.empty(3), np.empty((3, 3))
    velocity, angvel, res = np.empty(3), np.empty(3), np.empty(6)
    chirp_f = np.asarray(CHIRP_FREQUENCIES_HZ, dtype=float)
    chirp_d = np.asarray(CHIRP_DURATIONS_S, dtype=float)
    reach = fcfg[hk.F_REACH]
    m_ptr, d_ptr = model._address, data._address
    pending = 0
    status = hk.DONE
    try:
        while True:
            if icfg[hk.I_GRID] == 1:
                block = terrain.allocated_block()
                ist[hk.J_REGION] = 0 if block is None else 1
                if block is not None:
                    ist[hk.J_TI0], ist[hk.J_TI1], ist[hk.J_TJ0], ist[hk.J_TJ1] = block
                tarr = terrain.arrays()
            n_end = min(n_steps, int(ist[hk.J_STEP]) + single_wheel_fast.CHUNK_STEPS)
            status = hk.hsstm_rig_steps(
                m_ptr, d_ptr, n_end, pending, data.xpos, data.xmat, data.xipos, data.qpos,
                data.qvel, data.ctrl, data.xfrc_applied, icfg, fcfg, fst, ist, slip_vals, toe_vals,
                cam_vals, chirp_f, chirp_d, tire.x, tire.v, tire.f, tire.nrm, tire.wrench0,
                tire.tip_state, tire.cand, tire.prev_cand, lay.LI, lay.LF, lay.tab, lay.cth,
                lay.sth, lay.ylat, lay.tip_off, tire._law_addr, tire.lpar, gcode, gpar, tarr,
                tire.summary, tire._tips, tire._rows, tire._owner, tire._out, tire._gq, latfac,
                tire._imp, step_out, position, rotation, velocity, angvel, res, rec, ext, *mon)
            if status == hk.NEED_SAMPLE:
                tire._step_out = step_out      # the sample reads the rim at the end of the step
                monitor.sample()
                pending = 0                    # the next step starts with its mj_step1
                continue
            if status == hk.DONE and ist[hk.J_STEP] < n_steps:
                pending = 0                    # the next chunk
                continue
            if status != hk.NEED_REGION:
                break
            x, y = data.xpos[wheel_body, 0], data.xpos[wheel_body, 1]
            terrain.ensure_region(x - reach, x + reach, y - reach, y + reach)
            pending = 1
    finally:
        # hand the tire's and the monitor's state back (as HsstmTire.step leaves them)
        tire.time = float(fst[hk.S_TIRE_TIME])
        tire.pressure_work = float(fst[hk.S_PWORK])
        if ist[hk.J_STEP] > 0 or status == hk.SOIL_STATUS:     # a tire step completed
            tire._step_out = step_out
            tire.effective_radius_m = float(step_out[on.O_RADIUS])
            tire.n_active_tips = int(tire.summary[sk.S_NCAND]) * lay.n_tip
        if soil:
            terrain.version += int(ist[hk.J_STEP])     # SoilTire.advance bumps it every step
        if monitor is not None:
            monitor.phi = float(fst[hk.S_MON_PHI])
            monitor.k = int(ist[hk.J_MON_K])
    if status == hk.BLOWUP:
        raise tire.blowup_error(dt)
    if status == hk.SOIL_STATUS:
        raise tire.status_error(data.xpos[wheel_body].copy())
    if status == hk.SANK:
        out_sinkage = float(tire.lpar[sc.D_SINK]) if soil else 0.0
        raise SimulationBlowUp(
            f"single_wheel_rig pass {k_pass + 1}: wheel sank through the rig's travel at "
            f"t = {data.time:.3f} s (sinkage {out_sinkage:.3f} m): the soil "
            f"cannot carry {W:.0f} N on this wheel")
    if data.time != fst[rc.S_TIME]:  # MuJoCo advances time by exactly one timestep per step
        raise RuntimeError(f"rig fast path: MuJoCo time {data.time!r} != {fst[rc.S_TIME]!r}")
    for row, name in enumerate(names):
        extra_rec[name] = ext[row]
    return int(ist[hk.J_K])

