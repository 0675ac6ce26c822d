"""Single-contact-point Magic Formula tyre on rigid ground (SPEC section 4, option 1).

:class:`MagicFormulaTire` implements the common :class:`hsstm_mj.coupling.interface.TireModel`:
per step it finds the contact point on the terrain, the tyre deflection and vertical force, the
slips, the steady-state Magic Formula forces (:mod:`hsstm_mj.tread.magic_formula`), passes F_x,
F_y (and M_z) through the first-order relaxation (138) (:mod:`hsstm_mj.tread.relaxation`) and
returns the wrench transported to the wheel centre.

Geometry (TYDEX / MF-Tyre single contact point): the ground is taken as locally planar with the
terrain's height ``h`` and unit normal ``n`` at the point below the wheel (queried twice: below the
centre, then below the first contact estimate). With ``d`` the height of the wheel centre above that
plane, the contact point C lies in the wheel plane straight "below" the centre,
``C = centre - R_l z_C`` with the loaded radius ``R_l = d / (n . z_C)`` (for an upright wheel: the
centre minus ``d`` along the normal). The deflection is ``rho = R_omega - R_l`` with the free
radius ``R_omega = R0 (Q_RE0 + Q_V1 (Omega R0 / V0)^2)``.

Vertical force: MF 6.1 load-deflection (Pacejka 2012 (A3.3), MFeval ``calculateRhoRl61``)
``Fz = (1 + Q_V2 |Omega| R0/V0 - (Q_FCX Fx/Fz0)^2 - (Q_FCY Fy/Fz0)^2)(1 + PFZ1 dpi)
(Q_FZ1 rho/R0 + Q_FZ2 (rho/R0)^2) Fz0`` with ``Q_FZ1 = sqrt((Cz0 R0/Fz0)^2 - 4 Q_FZ2)`` when the
file does not give it (so that the stiffness at Fz0 is VERTICAL_STIFFNESS), or linear
``Cz0 (1 + PFZ1 dpi) rho``; plus ``VERTICAL_DAMPING * drho/dt``, never negative. Fx, Fy in the
Q_FCX / Q_FCY terms are those of the previous step.

Slips: ``kappa_MF = (R_e Omega - V_x) / V_x`` (denominator ``sign(V_x) max(|V_x|, SLIP_SPEED_EPS)``),
``alpha_MF = atan(V_cy / |V_cx|) = slip_angle`` of the interface (both ISO-W), ``gamma = camber`` of the
interface; MFeval's low-speed model (limits on) keeps the forces finite and smooth near standstill.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hsstm_mj.coupling.interface import (
    TireModel, TireOutput, WheelState, cross3, make_output, slip_quantities,
)
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.tread.magic_formula import (
    LIMIT_MODES, MFParameters, effective_rolling_radius, evaluate_point,
)
from hsstm_mj.tread.magic_formula_numba import N_OUT, O
from hsstm_mj.tread.relaxation import V_MIN_DEFAULT, relaxation_step
from hsstm_mj.tread.tir import TirFile

VERTICAL_MODELS = ("auto", "mf61", "linear")


def _c_and_w_axes(spin: np.ndarray, n: np.ndarray):
    """C- and W-axis frames as :func:`hsstm_mj.coupling.interface.c_and_w_axes` (same formulas),
    or None when the wheel plane is (nearly) parallel to the ground (``n . z_C < 1e-3``)."""
    x_c = cross3(spin, n)
    norm = math.sqrt(x_c @ x_c)
    if norm < 1e-3:
        return None
    x_c = x_c / norm
    z_c = cross3(x_c, spin)
    c_axes = np.empty((3, 3))
    c_axes[:, 0], c_axes[:, 1], c_axes[:, 2] = x_c, spin, z_c
    w_axes = np.empty((3, 3))
    w_axes[:, 0], w_axes[:, 1], w_axes[:, 2] = x_c, cross3(n, x_c), n
    return c_axes, w_axes


class MagicFormulaTire(TireModel):
    """Magic Formula tyre with relaxation, usable through the common tire interface.

    Parameters
    ----------
    params : MFParameters, TirFile or path of a ``.tir`` file
    pressure : inflation pressure [Pa] (default: the file's INFLPRES)
    limits : 'clip' | 'warn' | 'raise' | 'off' (see :mod:`hsstm_mj.tread.magic_formula`)
    use_alpha_star : MFeval useMode tens digit 2
    relaxation : 'tir' (lengths from the file at the current load: MF 6.x ``|Kxk/Cx|``,
        ``|Kya/Cy|``; MF 5.2 PTX/PTY), 'off' (steady state), or a pair
        ``(sigma_kappa, sigma_alpha)`` [m] of fixed lengths
    v_min : minimum transport speed in the relaxation time constant [m/s]
    vertical : 'auto' (MF 6.1 load-deflection when the file has Q_FZ2 and the discriminant is
        positive, else linear), 'mf61' or 'linear'
    """

    def __init__(self, params: MFParameters | TirFile | str | Path, *, pressure: float | None = None,
                 limits: str = "clip", use_alpha_star: bool = False,
                 relaxation: str | tuple[float, float] = "tir", v_min: float = V_MIN_DEFAULT,
                 vertical: str = "auto"):
        if not isinstance(params, MFParameters):
            params = MFParameters.from_tir(params)
        if limits not in LIMIT_MODES:
            raise InputError("unknown limits mode", key="limits", value=limits,
                             allowed=", ".join(LIMIT_MODES))
        if vertical not in VERTICAL_MODELS:
            raise InputError("unknown vertical model", key="vertical", value=vertical,
                             allowed=", ".join(VERTICAL_MODELS))
        if isinstance(relaxation, str):
            if relaxation not in ("tir", "off"):
                raise InputError("unknown relaxation option", key="relaxation", value=relaxation,
                                 allowed="'tir', 'off' or (sigma_kappa, sigma_alpha)")
            self._fixed_lengths = None
        else:
            lengths = tuple(float(v) for v in relaxation)
            if len(lengths) != 2 or min(lengths) < 0.0:
                raise InputError("relaxation lengths must be two values >= 0", key="relaxation",
                                 value=relaxation)
            self._fixed_lengths = lengths
        if v_min <= 0.0:
            raise InputError("v_min must be positive", key="v_min", value=v_min)
        self.params = params
        self.pressure = float(params.INFLPRES if pressure is None else pressure)
        self.limits = limits
        self.use_alpha_star = bool(use_alpha_star)
        self.relaxation = relaxation if isinstance(relaxation, str) else "fixed"
        self.v_min = float(v_min)
        self._dpi = (self.pressure - params.NOMPRES) / params.NOMPRES
        self._qfz1 = self._q_fz1()
        if vertical == "auto":
            vertical = "mf61" if (not params.is_mf52 and params.Q_FZ2 != 0.0
                                  and self._qfz1 is not None) else "linear"
        if vertical == "mf61" and self._qfz1 is None:
            raise InputError("MF 6.1 load-deflection needs (Cz0 R0/Fz0)^2 > 4 Q_FZ2",
                             source=params.source, key="Q_FZ2", value=params.Q_FZ2)
        self.vertical = vertical
        self.effective_radius_m = float(effective_rolling_radius(params, params.FNOMIN,
                                                                 pressure=self.pressure))
        self._out = np.empty(N_OUT)
        self.reset(None, None)

    # ------------------------------------------------------------------ state
    def reset(self, wheel: WheelState | None, terrain) -> None:
        """Zero the relaxation states (the tyre starts unloaded)."""
        self._lag = np.zeros(3)        # lagged Fx, Fy, Mz
        self._ss_prev = np.zeros(3)    # steady-state Fx, Fy, Mz of the previous step
        self._fxy_prev = np.zeros(2)   # Fx, Fy of the previous step (Q_FCX, Q_FCY terms)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"lag": self._lag.copy(), "ss_prev": self._ss_prev.copy(),
                "fxy_prev": self._fxy_prev.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        expected = {"lag": 3, "ss_prev": 3, "fxy_prev": 2}
        if set(state) != set(expected):
            raise InputError("state keys do not match", key="state", value=sorted(state),
                             allowed=", ".join(sorted(expected)))
        for k, n in expected.items():
            v = np.asarray(state[k], dtype=float)
            if v.shape != (n,):
                raise InputError(f"state '{k}' must have shape ({n},)", key=k, value=v.shape)
            setattr(self, f"_{k}", v.copy())

    # --------------------------------------------------------------- vertical
    def _q_fz1(self) -> float | None:
        p = self.params
        tir = p.tir
        if tir is not None and tir.find("Q_FZ1") is not None and p.Q_FZ1 != 0.0:
            return p.Q_FZ1
        disc = (p.VERTICAL_STIFFNESS * p.UNLOADED_RADIUS / p.FNOMIN) ** 2 - 4.0 * p.Q_FZ2
        return math.sqrt(disc) if disc > 0.0 else None

    def free_radius(self, omega: float) -> float:
        """``R_omega = R0 (Q_RE0 + Q_V1 (omega R0 / V0)^2)`` [m] (MFeval paper eq. 1)."""
        p = self.params
        return p.UNLOADED_RADIUS * (p.Q_RE0 + p.Q_V1 * (omega * p.UNLOADED_RADIUS / p.LONGVL) ** 2)

    def vertical_spring_force(self, deflection: float, omega: float = 0.0, fx: float = 0.0,
                              fy: float = 0.0) -> float:
        """Elastic vertical force for a deflection ``rho`` [m] (module docstring) [N]."""
        if deflection <= 0.0:
            return 0.0
        p = self.params
        if self.vertical == "linear":
            return p.VERTICAL_STIFFNESS * (1.0 + p.PFZ1 * self._dpi) * deflection
        r0, fz0 = p.UNLOADED_RADIUS, p.FNOMIN
        x = deflection / r0
        fcorr = ((1.0 + p.Q_V2 * (r0 / p.LONGVL) * abs(omega) - (p.Q_FCX * fx / fz0) ** 2
                  - (p.Q_FCY * fy / fz0) ** 2) * (1.0 + p.PFZ1 * self._dpi))
        return max(fcorr * (self._qfz1 * x + p.Q_FZ2 * x * x) * fz0, 0.0)

    def mf52_patch_coefficients(self) -> tuple[float, float]:
        """``(Q_A1, Q_A2)`` of the MF 5.2 contact-patch length, from the file or, when both are
        zero, from the vertical stiffness (MFeval ``calculateContactPatch``)."""
        p = self.params
        qa1, qa2 = p.Q_A1, p.Q_A2
        if qa1 == 0.0 and qa2 == 0.0:
            y = math.log10(p.UNLOADED_RADIUS * p.VERTICAL_STIFFNESS / p.FNOMIN)
            qa1 = -0.0388 * y ** 3 + 0.2509 * y ** 2 - 0.6283 * y + 0.6279
            qa2 = 1.693 * qa1 ** 2
        return qa1, qa2

    def contact_patch(self, fz: float) -> tuple[float, float]:
        """Half length ``a`` and half width ``b`` of the contact patch [m] (MFeval
        ``calculateContactPatch``: MF 6.1 paper eqs 9-10; MF 5.2 manual)."""
        p = self.params
        if fz <= 0.0:
            return 0.0, 0.0
        r0, w = p.UNLOADED_RADIUS, p.WIDTH
        if p.is_mf52:
            qa1, qa2 = self.mf52_patch_coefficients()
            return r0 * (qa2 * fz / p.FNOMIN + qa1 * math.sqrt(fz / p.FNOMIN)), 0.5 * w
        x = fz / (p.VERTICAL_STIFFNESS * (1.0 + p.PFZ1 * self._dpi) * r0)
        a = r0 * (p.Q_RA2 * x + p.Q_RA1 * math.sqrt(x))
        b = w * (p.Q_RB2 * x + p.Q_RB1 * x ** (1.0 / 3.0))
        return a, max(b, 0.0)

    # ------------------------------------------------------------------- step
    def _ground(self, terrain, x: float, y: float) -> tuple[float, np.ndarray]:
        ensure = getattr(terrain, "ensure_region", None)
        if ensure is not None:  # tiles near the wheel: the fast (numba) height query applies
            ensure(x - 0.5, x + 0.5, y - 0.5, y + 0.5)
        h, n = terrain.height_and_normal(np.array([x]), np.array([y]))
        n = np.asarray(n, dtype=float).reshape(-1, 3)[0]
        return float(np.asarray(h).ravel()[0]), n / np.linalg.norm(n)

    def _contact_geometry(self, wheel: WheelState, terrain):
        """Contact point in the wheel plane on the local ground plane (module docstring); None for
        a wheel lying (nearly) flat on the ground."""
        centre = np.asarray(wheel.position, dtype=float)
        spin = np.asarray(wheel.spin_axis, dtype=float)
        spin = spin / math.sqrt(spin @ spin)
        h, n = self._ground(terrain, centre[0], centre[1])
        ground_pt = np.array([centre[0], centre[1], h])
        for refine in (True, False):
            axes = _c_and_w_axes(spin, n)
            if axes is None:
                return None
            c_axes, w_axes = axes
            z_c = c_axes[:, 2]
            cos_g = float(n @ z_c)
            r_loaded = float(n @ (centre - ground_pt)) / cos_g
            contact = centre - r_loaded * z_c
            if refine:
                h, n = self._ground(terrain, contact[0], contact[1])
                ground_pt = np.array([contact[0], contact[1], h])
        return contact, n, c_axes, w_axes, r_loaded, cos_g

    def step(self, wheel: WheelState, terrain, dt: float) -> TireOutput:
        """Advance one step: contact, vertical force, slips, MF forces, relaxation, wrench.

        Returns
        -------
        TireOutput
            Wrench at the wheel centre (world); W-axis channels at the contact point; ``extra``
            holds ``Fz_spring``, ``deflection``, ``loaded_radius``, ``sigma_kappa``,
            ``sigma_alpha``, ``Fx_ss``, ``Fy_ss``, ``Mz_ss``, ``kappa_mf``, ``alpha_mf``,
            ``mf_flags``.
        """
        if dt <= 0.0:
            raise InputError("time step must be positive", key="dt", value=dt)
        p = self.params
        omega = wheel.spin_rate
        geometry = self._contact_geometry(wheel, terrain)
        free_r = self.free_radius(omega)
        if geometry is None or geometry[4] >= free_r:
            return self._airborne(wheel, terrain, geometry)
        contact, n, c_axes, w_axes, r_loaded, cos_g = geometry
        deflection = free_r - r_loaded
        v_centre = np.asarray(wheel.velocity, dtype=float)
        deflection_rate = -float(n @ v_centre) / cos_g
        fz_spring = self.vertical_spring_force(deflection, omega, *self._fxy_prev)
        fz = max(fz_spring + p.VERTICAL_DAMPING * deflection_rate, 0.0)

        re = float(effective_rolling_radius(p, fz, omega, self.pressure))
        self.effective_radius_m = re
        slips = slip_quantities(v_centre, omega, re, c_axes, n)
        vx = slips["v_x"]
        kappa_mf = slips["slip_ratio"] * (-1.0 if vx < 0.0 else 1.0)
        alpha_mf = slips["slip_angle_rad"]
        out = evaluate_point(p, fz, kappa_mf, alpha_mf, slips["camber_rad"], vx, self.pressure,
                             self._out, limits=self.limits, use_alpha_star=self.use_alpha_star)
        ss = np.array([out[O.FX], out[O.FY], out[O.MZ]])
        if self.relaxation == "off":
            lengths = np.zeros(3)
        elif self._fixed_lengths is not None:
            lengths = np.array([self._fixed_lengths[0], self._fixed_lengths[1], self._fixed_lengths[1]])
        else:
            lengths = np.array([out[O.SIGMA_KAPPA], out[O.SIGMA_ALPHA], out[O.SIGMA_ALPHA]])
        self._lag = relaxation_step(self._lag, self._ss_prev, ss, vx, lengths, dt, self.v_min)
        self._ss_prev = ss
        fx, fy, mz = (float(v) for v in self._lag)
        self._fxy_prev = np.array([fx, fy])

        force_w = np.array([fx, fy, fz])
        moment_w = np.array([out[O.MX], out[O.MY], mz])
        force_world = w_axes @ force_w
        moment_world = w_axes @ moment_w + cross3(contact - np.asarray(wheel.position), force_world)
        if not (np.all(np.isfinite(force_world)) and np.all(np.isfinite(moment_world))):
            raise SimulationBlowUp(f"MagicFormulaTire at t = {wheel.time:.6g} s: non-finite wrench "
                                   f"(Fz {fz!r}, kappa {kappa_mf!r}, alpha {alpha_mf!r}, vx {vx!r})")
        a, b = self.contact_patch(fz)
        extra = {"Fz_spring": fz_spring, "deflection": deflection, "loaded_radius": r_loaded,
                 "sigma_kappa": float(lengths[0]), "sigma_alpha": float(lengths[1]),
                 "Fx_ss": float(ss[0]), "Fy_ss": float(ss[1]), "Mz_ss": float(ss[2]),
                 "kappa_mf": kappa_mf, "alpha_mf": alpha_mf, "mf_flags": float(out[O.FLAGS])}
        return make_output(force_world, moment_world, contact, n, wheel, re, 0.0, 4.0 * a * b,
                           extra=extra)

    def _airborne(self, wheel: WheelState, terrain, geometry) -> TireOutput:
        """No ground contact: zero wrench, relaxation states cleared."""
        self.reset(wheel, terrain)
        if geometry is None:
            _, n = self._ground(terrain, wheel.position[0], wheel.position[1])
            contact = np.asarray(wheel.position, dtype=float)
        else:
            contact, n = geometry[0], geometry[1]
        zeros = np.zeros(3)
        return make_output(zeros, zeros, contact, n, wheel, self.effective_radius_m, 0.0, 0.0,
                           extra={"Fz_spring": 0.0, "deflection": 0.0,
                                  "loaded_radius": float(geometry[4]) if geometry else math.inf})
