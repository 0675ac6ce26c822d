"""The HSSTM flexible tire as a :class:`~hsstm_mj.coupling.interface.TireModel`.

``HsstmTire.step(wheel, terrain, dt)`` advances the lumped-mass structure over one MuJoCo step with
the rim moving at the wheel's current twist (pose interpolated linearly over the step), lets the
contact law act on the tread tips every substep, and returns the step-averaged reaction of the
sidewalls on the rim as the spindle wrench (SPEC (103)-(108)), its frames and slip computed in one
compiled call (:func:`~hsstm_mj.tire.output_numba.step_output`, the arithmetic of
:func:`~hsstm_mj.coupling.interface.make_output`).
"""
from __future__ import annotations

import numpy as np

from hsstm_mj.coupling.interface import (SLIP_SPEED_EPS, ContactField, TireModel, TireOutput,
                                         WheelState, cross3, output_from_frames)
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.tire import output_numba as on
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import ContactLaw, get_contact_law
from hsstm_mj.tire.ground_shapes import GROUND_GRID, GroundShape, flat_plane_of, resolve_ground
from hsstm_mj.tire.params import TireParams, load_tire
from hsstm_mj.tire.structure import (TireLayout, build_layout, lateral_factor, stable_substep,
                                     substeps_for)

_STATE_KEYS = ("x", "v", "f", "nrm", "wrench0", "tip_state", "cand", "prev_cand")
_NO_GROUND = GroundShape.flat(-1.0e6)
#: ground parameters of a terrain grid (unused by the grid query; read-only)
_NO_GPAR = np.zeros(1)


class HsstmTire(TireModel):
    """Lumped-mass flexible tire (SPEC section 3) with a replaceable tread contact law (section 4).

    Parameters
    ----------
    params : TireParams or str
        Parameter set, or the name / path of a tire file (:func:`~hsstm_mj.tire.params.load_tire`).
    contact_law : str or ContactLaw, optional
        Overrides the file's ``contact.law`` (e.g. a LuGre brush registered elsewhere).
    lpar : ndarray, optional
        Law parameters; default ``contact_law.pack(params)``.
    """

    #: contact frame of the output: the mean ground normal of the loaded tips and the loaded radius
    #: along it (False), or world ``z`` and the height of the rim over the patch centre (True);
    #: see :func:`~hsstm_mj.tire.output_numba.step_output`
    _level_ground_frame = False

    def __init__(self, params: TireParams | str, contact_law: str | ContactLaw | None = None,
                 lpar: np.ndarray | None = None):
        self.params = params if isinstance(params, TireParams) else load_tire(params)
        if contact_law is None:
            contact_law = self.params.law
        self.law = contact_law if isinstance(contact_law, ContactLaw) else get_contact_law(contact_law)
        self.lpar = np.ascontiguousarray(self.law.pack(self.params) if lpar is None else lpar,
                                         dtype=np.float64)
        self.layout: TireLayout = build_layout(self.params)
        self._law_addr = self.law.address
        lay = self.layout
        n, nt = lay.n_mass, lay.n_mass * lay.n_tip
        self.x = np.zeros((n, 3))
        self.v = np.zeros((n, 3))
        self.f = np.zeros((n, 3))
        self.nrm = np.zeros((n, 3))
        self.wrench0 = np.zeros(9)
        self.tip_state = np.zeros((nt, self.law.n_state))
        self.cand = np.zeros(n, dtype=np.int64)
        self.prev_cand = np.zeros(n, dtype=np.int64)
        self.summary = np.zeros(sk.N_SUMMARY)
        self._tips = np.zeros((nt, sk.N_TIPCOL))
        self._rows = np.zeros(nt, dtype=np.int64)
        self._owner = np.zeros(nt, dtype=np.int64)
        self._out = np.zeros((nt, sk.N_OUTCOL))
        self._gq = np.zeros((nt, 4))
        self._imp = sk.work_planes(self.layout.LI, self.layout.ylat)
        self._flat_of = (None, None)   # (terrain, its plane or None): see _ground
        self.n_active_tips = 0
        self.effective_radius_m = self.params.unloaded_radius
        self.time = 0.0
        self.pressure_work = 0.0
        #: everything the last step reports (layout ``O_*`` of :mod:`hsstm_mj.tire.output_numba`);
        #: before the first step the rim end is the origin with the spin axis along y
        self._step_out = np.zeros(on.N_STEP_OUT)
        self._step_out[on.O_RIM_AXIS + 1] = 1.0
        self._n_tip = lay.n_tip          # tips per mass (the layout property costs a lookup)
        self._ready = False
        self.h_max = stable_substep(lay, self.law)
        self._nsub: dict[float, int] = {}
        #: per MuJoCo step length: (substeps, lateral-bending factor)
        self._per_dt: dict[float, tuple[int, np.ndarray]] = {}

    # ------------------------------------------------------------------ set-up
    def reset(self, wheel: WheelState, terrain=None) -> None:
        """Place the tire in its inflated reference shape on the rim, moving rigidly with it."""
        lay = self.layout
        self.x[:] = lay.world_positions(wheel.position, wheel.rotation)
        r = self.x - np.asarray(wheel.position)[None, :]
        self.v[:] = np.asarray(wheel.velocity)[None, :] + np.cross(wheel.angular_velocity, r)
        self.tip_state[:] = 0.0
        self.cand[:] = 0
        self.prev_cand[:] = 0
        self.time = float(wheel.time)
        self.pressure_work = 0.0
        self._refresh_forces(wheel, terrain)
        self._ready = True

    #: the terrain tiles allocated each step: a square of this many unloaded radii around the rim
    REGION_RADII = 1.2

    def _ground(self, wheel: WheelState, terrain):
        if terrain is None:          # no ground: a plane far below (no tip is ever a candidate)
            terrain = _NO_GROUND
        if isinstance(terrain, GroundShape):
            return terrain.code, terrain.params, terrain._dummy
        if terrain is not self._flat_of[0]:     # a rigid grid built flat: its plane, no tiles
            self._flat_of = (terrain, flat_plane_of(terrain))
        flat = self._flat_of[1]
        if flat is not None:
            return flat.code, flat.params, flat._dummy
        if hasattr(terrain, "ensure_region"):
            r = self.REGION_RADII * self.params.unloaded_radius
            x, y, _ = wheel.position.tolist()
            terrain.ensure_region(x - r, x + r, y - r, y + r)
            if hasattr(terrain, "arrays"):          # a terrain grid (resolve_ground's first case)
                return GROUND_GRID, _NO_GPAR, terrain.arrays()
        below = np.asarray(wheel.position) - np.array([0.0, 0.0, self.params.unloaded_radius])
        return resolve_ground(terrain, near_point=below)

    def _refresh_forces(self, wheel: WheelState, terrain) -> None:
        """Recompute the cached explicit forces at the current state (no time advance)."""
        lay = self.layout
        gcode, gpar, tarr = self._ground(wheel, terrain)
        sk.select_candidates(self.x, self.v, lay.LF, gcode, gpar, tarr, 0.0, self.cand, self._gq)
        self.prev_cand[:] = self.cand
        sk.evaluate_once(self.x, self.v, self.f, self.nrm, self.wrench0, self.tip_state, self.cand,
                         lay.LI, lay.LF, lay.tab, lay.cth, lay.sth, lay.ylat, lay.tip_off,
                         np.asarray(wheel.position, float), np.ascontiguousarray(wheel.rotation),
                         np.asarray(wheel.velocity, float),
                         np.asarray(wheel.angular_velocity, float), self._law_addr, self.lpar,
                         gcode, gpar, tarr, self.summary, self._tips, self._rows, self._owner,
                         self._out, 0.0, self._imp)
        self.wrench0[6:] = self.contact_forces().sum(axis=0) if self.summary[sk.S_NTIPS] else 0.0

    def substeps(self, dt: float) -> int:
        """Substeps used for a MuJoCo step ``dt`` (chosen from the stiffnesses and masses)."""
        n = self._nsub.get(dt)
        if n is None:
            n = self._nsub[dt] = substeps_for(self.layout, self.h_max, dt)
        return n

    # ------------------------------------------------------------------ stepping
    def step_constants(self, dt: float) -> tuple[int, np.ndarray]:
        """``(substeps, lateral-bending factor)`` for MuJoCo steps of ``dt`` (cached)."""
        per_dt = self._per_dt.get(dt)
        if per_dt is None:
            nsub = self.substeps(dt)
            per_dt = self._per_dt[dt] = (nsub, lateral_factor(self.layout, dt / nsub))
        return per_dt

    def blowup_error(self, dt: float) -> SimulationBlowUp:
        """The error of a step of ``dt`` whose summary flags a blow-up (``S_BLOWUP``)."""
        lay = self.layout
        k = int(self.summary[sk.S_BLOWUP]) - 1
        where = f"mass {k} (segment {k // lay.n_elm}, lateral {k % lay.n_elm})" if k >= 0 \
            else "spindle wrench"
        return SimulationBlowUp(
            f"HSSTM tire '{self.params.name}' at t = {self.time + dt:.6g} s: {where} left the "
            f"tire (non-finite or beyond 4 belt radii from the rim) after {self.substeps(dt)} "
            f"substeps of {dt / self.substeps(dt):.3g} s; check the stiffness / damping values "
            "and the ground")

    def advance(self, wheel: WheelState, terrain, dt: float) -> np.ndarray:
        """Advance the structure over ``dt``; returns the raw summary vector (``S_*`` indices)."""
        if not self._ready:
            self.reset(wheel, terrain)
        lay = self.layout
        nsub, latfac = self.step_constants(dt)
        gcode, gpar, tarr = self._ground(wheel, terrain)
        position = np.ascontiguousarray(wheel.position, dtype=float)
        rotation = np.ascontiguousarray(wheel.rotation, dtype=float)
        velocity = np.ascontiguousarray(wheel.velocity, dtype=float)
        angular_velocity = np.ascontiguousarray(wheel.angular_velocity, dtype=float)
        sk.advance(self.x, self.v, self.f, self.nrm, self.wrench0, self.tip_state, self.cand,
                   self.prev_cand, lay.LI, lay.LF, lay.tab, lay.cth, lay.sth, lay.ylat, lay.tip_off,
                   position, rotation, velocity, angular_velocity, dt, nsub,
                   self._law_addr, self.lpar, gcode, gpar, tarr, self.summary, self._tips,
                   self._rows, self._owner, self._out, self._gq, latfac, self._imp)
        s = self.summary
        if s[sk.S_BLOWUP] != 0.0:
            raise self.blowup_error(dt)
        self.time += dt
        out = np.empty(on.N_STEP_OUT)
        on.step_output(s, position, rotation, velocity, angular_velocity, dt,
                       self.params.unloaded_radius, self._level_ground_frame, SLIP_SPEED_EPS, out)
        self._step_out = out
        self.pressure_work += s[sk.S_PWORK]
        self.n_active_tips = int(s[sk.S_NCAND]) * self._n_tip
        return s

    @property
    def rim_end(self) -> tuple[np.ndarray, np.ndarray]:
        """Rim centre and spin axis at the end of the last step (world), for
        :meth:`belt_deflection`."""
        out = self._step_out
        return out[on.O_RIM_CENTRE:on.O_RIM_CENTRE + 3], out[on.O_RIM_AXIS:on.O_RIM_AXIS + 3]

    def step(self, wheel: WheelState, terrain, dt: float) -> TireOutput:
        """Advance one MuJoCo step and return the spindle wrench and contact channels."""
        s = self.advance(wheel, terrain, dt)
        out = self._step_out
        self.effective_radius_m = float(out[on.O_RADIUS])
        sinkage, extra = self._channels(s)
        return output_from_frames(out[on.O_FORCE:on.O_FORCE + 3], out[on.O_MOMENT:on.O_MOMENT + 3],
                                  out[on.O_CENTRE:on.O_CENTRE + 3], out[on.O_NORMAL:on.O_NORMAL + 3],
                                  out[on.O_FRAMES:], sinkage, float(s[sk.S_AREA]), extra=extra)

    def _channels(self, s: np.ndarray) -> tuple[float, dict]:
        """Sinkage [m] and the model's extra channels of the step with summary ``s``."""
        return 0.0, {"Fz_contact": float(s[sk.S_CFZ]), "contact_tips": float(s[sk.S_NTIPS]),
                     "max_penetration": float(s[sk.S_MAXPEN]), "substeps": float(s[sk.S_NSUB])}

    # ------------------------------------------------------------------ diagnostics
    def contact_field(self) -> ContactField:
        """Tips of the last evaluation that touch the ground: points, areas, pressure, shear."""
        n = int(np.count_nonzero(self.cand)) * self.layout.n_tip
        o = self._out[:n]
        on = o[:, sk.O_CONTACT] > 0.0
        o = o[on]
        area = np.where(o[:, sk.O_PRESSURE] > 0, o[:, sk.O_NORMAL] / np.maximum(o[:, sk.O_PRESSURE],
                                                                              1e-30), 0.0)
        return ContactField(points=o[:, sk.O_POINT:sk.O_POINT + 3].copy(), area=area,
                            pressure=o[:, sk.O_PRESSURE].copy(),
                            shear=o[:, sk.O_SHEAR1:sk.O_SHEAR2 + 1].copy(),
                            sinkage=np.zeros(len(o)))

    def contact_tips(self) -> dict[str, np.ndarray]:
        """Tips in contact at the last evaluation.

        Returns
        -------
        dict
            ``rows`` (tip index ``mass * n_tip + tip``, the row of ``tip_state``), world ``points``
            (n, 3) [m] (where the law puts the tip's contact: the force-weighted centroid of its
            loaded cells), undeflected tip ``positions`` and ``velocities`` (n, 3) as handed to
            the law [m, m/s], its circumferential direction ``e_t`` (n, 3), ``normal_force`` (n,)
            [N], normal ``pressure`` (n,) [Pa] and world ``shear`` stress vectors (n, 3) [Pa] (the
            law's components along the tip's ``e_t`` and ``e_y`` combined).
        """
        n = int(np.count_nonzero(self.cand)) * self.layout.n_tip
        on = self._out[:n, sk.O_CONTACT] > 0.0
        o, t = self._out[:n][on], self._tips[:n][on]
        shear = (o[:, sk.O_SHEAR1, None] * t[:, sk.T_ET:sk.T_ET + 3]
                 + o[:, sk.O_SHEAR2, None] * t[:, sk.T_EY:sk.T_EY + 3])
        return {"rows": self._rows[:n][on].copy(), "points": o[:, sk.O_POINT:sk.O_POINT + 3].copy(),
                "positions": t[:, sk.T_POS:sk.T_POS + 3].copy(),
                "velocities": t[:, sk.T_VEL:sk.T_VEL + 3].copy(),
                "e_t": t[:, sk.T_ET:sk.T_ET + 3].copy(), "normal_force": o[:, sk.O_NORMAL].copy(),
                "pressure": o[:, sk.O_PRESSURE].copy(), "shear": shear}

    def belt_deflection(self) -> dict[str, np.ndarray]:
        """Belt masses against the rim at the end of the last step, ``(n_seg, n_elm)`` arrays.

        ``angle_rad``: position around the spin axis from the downward vertical, positive towards
        the wheel heading ``x_C = normalise(y_C x z)``; ``radial_m``: radial deflection ``r_b - r``
        (``r`` the distance from the spin axis, ``r_b`` the inflated reference radius; positive
        inwards, sidewall compression included); ``lateral_m``: displacement along the spin axis
        from the mass's reference position.
        """
        c, ey = self.rim_end
        ey = ey / np.linalg.norm(ey)
        xc = cross3(ey, (0.0, 0.0, 1.0))
        xc /= np.linalg.norm(xc)
        zc = cross3(xc, ey)
        rel = self.x - c[None, :]
        a, b, y = rel @ xc, rel @ zc, rel @ ey
        lay = self.layout
        shape = (lay.n_seg, lay.n_elm)
        return {"angle_rad": np.arctan2(a, -b).reshape(shape),
                "radial_m": (self.params.belt_radius - np.hypot(a, b)).reshape(shape),
                "lateral_m": (y - np.tile(lay.ylat, lay.n_seg)).reshape(shape)}

    def contact_forces(self) -> np.ndarray:
        """``(n, 3)`` world forces of the tips in contact at the last evaluation."""
        n = int(np.count_nonzero(self.cand)) * self.layout.n_tip
        o = self._out[:n]
        return o[o[:, sk.O_CONTACT] > 0.0, 0:3].copy()

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray]:
        st = {k: getattr(self, k).copy() for k in _STATE_KEYS}
        st["time"] = np.array(self.time)
        return st

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        missing = [k for k in _STATE_KEYS if k not in state]
        if missing:
            raise InputError("tire state is missing arrays", key=", ".join(missing),
                             allowed=", ".join(_STATE_KEYS + ("time",)))
        for k in _STATE_KEYS:
            arr = np.asarray(state[k])
            if arr.shape != getattr(self, k).shape:
                raise InputError("tire state array has the wrong shape", key=k, value=arr.shape,
                                 allowed=str(getattr(self, k).shape))
            getattr(self, k)[...] = arr
        self.time = float(state.get("time", self.time))
        self._ready = True
