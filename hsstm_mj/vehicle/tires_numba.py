"""Compiled multi-wheel Magic Formula tyre step: every wheel of a vehicle in one ``@njit`` call.

:func:`mf_wheels_step` does, for all wheels at once and between ``mj_step1`` and ``mj_step2``,
exactly what :class:`hsstm_mj.coupling.hook.TireCoupling` does with one
:class:`hsstm_mj.tread.mf_tire.MagicFormulaTire` per wheel (the general, Python path): it reads the
wheel pose and twist from MuJoCo's arrays, finds the contact point on flat rigid ground, computes
the vertical force (MF 6.1 load-deflection or linear, plus damping), the slips, the steady-state
Magic Formula forces (the kernel :func:`hsstm_mj.tread.magic_formula_numba.mf_point`, imported,
not copied), the first-order relaxation (138) of F_x, F_y, M_z and writes the wrench into
``xfrc_applied`` at the body COM. The formulas are those of the modules named; the test
``tests/vehicle/test_tires_numba.py`` checks that both paths give the same forces.

Wheel kinematics from MuJoCo (valid after ``mj_step1``): centre ``xpos[b]``, spin axis = column 1
of ``xmat[b]``, angular velocity ``cvel[b, 0:3]`` (world) and the centre velocity moved from the
subtree COM of the root body, ``v = cvel[b, 3:6] - (xpos[b] - subtree_com[root]) x omega`` (what
``mj_objectVelocity`` computes; ``cvel`` is *not* the velocity of the body origin).

Mirroring (a left-hand ``.tir`` on the right side of the car, as ADAMS and MF-Tyre do it): the
kernel is evaluated at ``(-alpha, -gamma)`` and ``F_y``, ``M_x``, ``M_z`` change sign. That is the
same as reflecting the world in a vertical plane, which is how the Python path does it
(:class:`hsstm_mj.vehicle.tires.MirroredTire`).

Layouts (all float64): per-wheel options ``cfg[k, C_*]``, state ``state[k, S_*]`` (relaxation states
as in :meth:`MagicFormulaTire.get_state`), outputs ``out[k, W_*]``.
"""
from __future__ import annotations

import math

import numba

from hsstm_mj.tread.magic_formula_numba import O, P, mf_point

# ------------------------------------------------------------------ per-wheel options cfg[k, :]
C_MIRROR = 0          # 1.0: evaluate the .tir mirrored (right-hand side of the vehicle)
C_PRESSURE = 1        # inflation pressure [Pa]
C_DPI = 2             # (p - NOMPRES) / NOMPRES
C_QFZ1 = 3            # Q_FZ1 used by the MF 6.1 load-deflection
C_VERTICAL = 4        # 1.0: MF 6.1 load-deflection, 0.0: linear
C_LIMITS = 5          # 1.0: validity limits and low-speed model on (MFeval useMode 1xx)
C_ALPHA_STAR = 6      # 1.0: MFeval useMode tens digit 2
C_RELAX = 7           # 0: lengths from the file, 1: off (steady state), 2: fixed lengths
C_SIGMA_KAPPA = 8     # fixed relaxation lengths [m] (C_RELAX = 2)
C_SIGMA_ALPHA = 9
C_V_MIN = 10          # minimum transport speed of the relaxation [m/s]
C_SLIP_EPS = 11       # slip-ratio denominator floor [m/s] (interface.SLIP_SPEED_EPS)
N_CFG = 12

# ------------------------------------------------------------------ per-wheel state state[k, :]
S_LAG = 0             # lagged Fx, Fy, Mz (3)
S_SS_PREV = 3         # steady-state Fx, Fy, Mz of the previous step (3)
S_FXY_PREV = 6        # Fx, Fy of the previous step (2)
N_STATE = 8

# ------------------------------------------------------------------ per-wheel outputs out[k, :]
W_FORCE = 0           # world force at the wheel centre (3) [N]
W_MOMENT = 3          # world moment about the wheel centre (3) [N m]
W_FX, W_FY, W_FZ = 6, 7, 8          # W-axis force at the contact centre [N]
W_MX, W_MY, W_MZ = 9, 10, 11        # W-axis moment at the contact centre [N m]
W_KAPPA = 12          # slip ratio (199) of the interface, (R_e Omega - V_x) / max(|V_x|, eps)
W_ALPHA = 13          # ISO-W slip angle atan2(V_cy, |V_cx|) [rad]
W_GAMMA = 14          # camber asin(n . y_C) [rad]
W_VX = 15             # wheel-centre speed along x_C [m/s]
W_OMEGA = 16          # spin rate [rad/s]
W_RE = 17             # effective rolling radius [m]
W_DEFLECTION = 18     # tyre deflection [m]
W_FZ_SPRING = 19      # elastic part of Fz [N]
W_CONTACT = 20        # contact point, world (3) [m]
W_FLAGS = 23          # MF validity flags of the step (magic_formula_numba.FLAG_*)
W_IN_CONTACT = 24     # 1.0 in contact, 0.0 airborne
W_FX_SS, W_FY_SS, W_MZ_SS = 25, 26, 27   # steady-state (unlagged) values
W_SIGMA_KAPPA, W_SIGMA_ALPHA = 28, 29    # relaxation lengths used [m]
W_R_LOADED = 30       # loaded radius, centre to the ground plane in the wheel plane [m] (inf: none)
N_WOUT = 31


@numba.njit(cache=True, inline="always")
def _relax(lag, prev, new, speed, length, dt):
    """Ramp-invariant update of (138) (:func:`hsstm_mj.tread.relaxation.relaxation_step`, scalar):
    ``new + (lag - prev) e^-h - (new - prev)(1 - e^-h)/h``, ``h = speed dt / L``; no lag for
    ``L <= 0``."""
    if length <= 0.0:
        return new
    h = speed * dt / length
    decay = math.exp(-h)
    ramp = -math.expm1(-h) / h if h > 1e-12 else 1.0 - 0.5 * h
    return new + (lag - prev) * decay - (new - prev) * ramp


@numba.njit(cache=True)
def mf_wheel(par, cfg, state, p0, p1, p2, y0, y1, y2, v0, v1, v2, w0, w1, w2, ground_h, dt, mf_out,
             out):
    """One wheel on flat rigid ground ``z = ground_h``: fills ``out`` (W_* layout), advances
    ``state``.

    Parameters
    ----------
    par : MF parameter vector (:class:`~hsstm_mj.tread.magic_formula_numba.P` layout)
    cfg : (N_CFG,) options of the wheel, state : (N_STATE,) its relaxation state
    p0, p1, p2 : wheel centre (world) [m]
    y0, y1, y2 : spin axis, column 1 of the world-from-body rotation (unnormalised)
    v0, v1, v2 : centre velocity (world) [m/s]; w0, w1, w2 : angular velocity (world) [rad/s]
    ground_h : ground height [m]; dt : step [s]
    mf_out : (N_OUT,) scratch for :func:`mf_point`; out : (N_WOUT,) outputs
    """
    yn = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    s0, s1, s2 = y0 / yn, y1 / yn, y2 / yn
    omega = w0 * y0 + w1 * y1 + w2 * y2
    r0 = par[P.UNLOADED_RADIUS]
    vref = par[P.LONGVL]
    fz0 = par[P.FNOMIN]
    free_r = r0 * (par[P.Q_RE0] + par[P.Q_V1] * (omega * r0 / vref) ** 2)
    out[W_OMEGA] = omega
    # C axes on the plane n = (0, 0, 1): x_C = spin x n, z_C = x_C x spin
    xc0, xc1 = s1, -s0
    xn = math.sqrt(xc0 * xc0 + xc1 * xc1)
    airborne = xn < 1e-3
    r_loaded = math.inf
    zc0 = zc1 = zc2 = 0.0
    if not airborne:
        xc0, xc1 = xc0 / xn, xc1 / xn
        zc0 = xc1 * s2
        zc1 = -xc0 * s2
        zc2 = xc0 * s1 - xc1 * s0
        cos_g = zc2
        r_loaded = (p2 - ground_h) / cos_g
        airborne = r_loaded >= free_r
    if airborne:
        for i in range(N_STATE):
            state[i] = 0.0
        for i in range(N_WOUT):
            out[i] = 0.0
        out[W_OMEGA] = omega
        if math.isinf(r_loaded):        # wheel plane parallel to the ground: the centre
            out[W_CONTACT], out[W_CONTACT + 1], out[W_CONTACT + 2] = p0, p1, p2
        else:                           # the ground point below, as MagicFormulaTire reports it
            out[W_CONTACT] = p0 - r_loaded * zc0
            out[W_CONTACT + 1] = p1 - r_loaded * zc1
            out[W_CONTACT + 2] = p2 - r_loaded * zc2
        out[W_RE] = free_r
        out[W_R_LOADED] = r_loaded
        return
    cx = p0 - r_loaded * zc0
    cy = p1 - r_loaded * zc1
    cz = p2 - r_loaded * zc2
    deflection = free_r - r_loaded
    deflection_rate = -v2 / cos_g
    # vertical force: MF 6.1 load-deflection (Pacejka 2012 (A3.3)) or linear, plus damping
    dpi = cfg[C_DPI]
    if cfg[C_VERTICAL] > 0.5:
        x = deflection / r0
        fx_prev, fy_prev = state[S_FXY_PREV], state[S_FXY_PREV + 1]
        fcorr = ((1.0 + par[P.Q_V2] * (r0 / vref) * abs(omega) - (par[P.Q_FCX] * fx_prev / fz0) ** 2
                  - (par[P.Q_FCY] * fy_prev / fz0) ** 2) * (1.0 + par[P.PFZ1] * dpi))
        fz_spring = max(fcorr * (cfg[C_QFZ1] * x + par[P.Q_FZ2] * x * x) * fz0, 0.0)
    else:
        fz_spring = par[P.VERTICAL_STIFFNESS] * (1.0 + par[P.PFZ1] * dpi) * deflection
    fz = max(fz_spring + par[P.VERTICAL_DAMPING] * deflection_rate, 0.0)
    # effective rolling radius (magic_formula.effective_rolling_radius)
    cz0 = par[P.VERTICAL_STIFFNESS] * (1.0 + par[P.PFZ1] * dpi)
    re = free_r - (fz0 / cz0) * (par[P.DREFF] * math.atan(par[P.BREFF] * fz / fz0)
                                 + par[P.FREFF] * fz / fz0)
    # slips (interface.slip_quantities)
    vx = xc0 * v0 + xc1 * v1
    vy = s0 * v0 + s1 * v1 + s2 * v2
    r_omega = re * omega
    kappa = (r_omega - vx) / max(abs(vx), cfg[C_SLIP_EPS])
    kappa_mf = -kappa if vx < 0.0 else kappa
    alpha = math.atan2(vy, abs(vx))
    gamma = math.asin(min(1.0, max(-1.0, s2)))
    mirror = cfg[C_MIRROR] > 0.5
    sgn = -1.0 if mirror else 1.0
    mf_point(par, fz, kappa_mf, sgn * alpha, sgn * gamma, vx, cfg[C_PRESSURE],
             cfg[C_LIMITS] > 0.5, cfg[C_ALPHA_STAR] > 0.5, mf_out)
    fx_ss = mf_out[O.FX]
    fy_ss = sgn * mf_out[O.FY]
    mz_ss = sgn * mf_out[O.MZ]
    mx = sgn * mf_out[O.MX]
    my = mf_out[O.MY]
    relax = cfg[C_RELAX]
    if relax > 1.5:
        sig_k, sig_a = cfg[C_SIGMA_KAPPA], cfg[C_SIGMA_ALPHA]
    elif relax > 0.5:
        sig_k, sig_a = 0.0, 0.0
    else:
        sig_k, sig_a = mf_out[O.SIGMA_KAPPA], mf_out[O.SIGMA_ALPHA]
    speed = max(abs(vx), cfg[C_V_MIN])
    fx = _relax(state[S_LAG], state[S_SS_PREV], fx_ss, speed, sig_k, dt)
    fy = _relax(state[S_LAG + 1], state[S_SS_PREV + 1], fy_ss, speed, sig_a, dt)
    mz = _relax(state[S_LAG + 2], state[S_SS_PREV + 2], mz_ss, speed, sig_a, dt)
    state[S_LAG], state[S_LAG + 1], state[S_LAG + 2] = fx, fy, mz
    state[S_SS_PREV], state[S_SS_PREV + 1], state[S_SS_PREV + 2] = fx_ss, fy_ss, mz_ss
    state[S_FXY_PREV], state[S_FXY_PREV + 1] = fx, fy
    # W axes: x_W = x_C, y_W = n x x_C = (-xc1, xc0, 0), z_W = n
    f0 = xc0 * fx - xc1 * fy
    f1 = xc1 * fx + xc0 * fy
    f2 = fz
    a0, a1, a2 = cx - p0, cy - p1, cz - p2
    out[W_FORCE], out[W_FORCE + 1], out[W_FORCE + 2] = f0, f1, f2
    out[W_MOMENT] = xc0 * mx - xc1 * my + (a1 * f2 - a2 * f1)
    out[W_MOMENT + 1] = xc1 * mx + xc0 * my + (a2 * f0 - a0 * f2)
    out[W_MOMENT + 2] = mz + (a0 * f1 - a1 * f0)
    out[W_FX], out[W_FY], out[W_FZ] = fx, fy, fz
    out[W_MX], out[W_MY], out[W_MZ] = mx, my, mz
    out[W_KAPPA] = kappa
    out[W_ALPHA] = alpha
    out[W_GAMMA] = gamma
    out[W_VX] = vx
    out[W_RE] = re
    out[W_DEFLECTION] = deflection
    out[W_FZ_SPRING] = fz_spring
    out[W_CONTACT], out[W_CONTACT + 1], out[W_CONTACT + 2] = cx, cy, cz
    out[W_FLAGS] = mf_out[O.FLAGS]
    out[W_IN_CONTACT] = 1.0
    out[W_FX_SS], out[W_FY_SS], out[W_MZ_SS] = fx_ss, fy_ss, mz_ss
    out[W_SIGMA_KAPPA], out[W_SIGMA_ALPHA] = sig_k, sig_a
    out[W_R_LOADED] = r_loaded


@numba.njit(cache=True)
def mf_wheels_step(par, cfg, state, bodies, root, xpos, xmat, xipos, cvel, subtree_com,
                   ground_h, dt, mf_out, out, xfrc):
    """All wheels of a vehicle: kinematics from MuJoCo, :func:`mf_wheel`, ``xfrc_applied``.

    Parameters
    ----------
    par : (n_wheels, len(PARAM_NAMES)) MF parameter vectors
    cfg, state, out : (n_wheels, N_CFG / N_STATE / N_WOUT) options, state, outputs
    bodies : (n_wheels,) int64 wheel body ids; root : body id of the vehicle's root (free) body
    xpos, xmat, xipos, cvel, subtree_com : MuJoCo's arrays (after ``mj_step1``)
    ground_h : flat ground height [m]; dt : step [s]
    mf_out : (magic_formula_numba.N_OUT,) scratch; xfrc : MuJoCo's ``xfrc_applied`` (written)

    Returns
    -------
    int : -1 when every wrench is finite, else the index of the first wheel with a non-finite one
    """
    bad = -1
    for k in range(bodies.shape[0]):
        b = bodies[k]
        p0, p1, p2 = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        w0, w1, w2 = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        # v = v_com - (p - c) x omega (mj_objectVelocity / mju_transformSpatial)
        d0, d1, d2 = p0 - subtree_com[root, 0], p1 - subtree_com[root, 1], p2 - subtree_com[root, 2]
        v0 = cvel[b, 3] - (d1 * w2 - d2 * w1)
        v1 = cvel[b, 4] - (d2 * w0 - d0 * w2)
        v2 = cvel[b, 5] - (d0 * w1 - d1 * w0)
        o = out[k]
        mf_wheel(par[k], cfg[k], state[k], p0, p1, p2, xmat[b, 1], xmat[b, 4], xmat[b, 7],
                 v0, v1, v2, w0, w1, w2, ground_h, dt, mf_out, o)
        f0, f1, f2 = o[W_FORCE], o[W_FORCE + 1], o[W_FORCE + 2]
        # wrench_at_com: T = M + (centre - xipos) x F
        a0, a1, a2 = p0 - xipos[b, 0], p1 - xipos[b, 1], p2 - xipos[b, 2]
        xfrc[b, 0], xfrc[b, 1], xfrc[b, 2] = f0, f1, f2
        xfrc[b, 3] = o[W_MOMENT] + a1 * f2 - a2 * f1
        xfrc[b, 4] = o[W_MOMENT + 1] + a2 * f0 - a0 * f2
        xfrc[b, 5] = o[W_MOMENT + 2] + a0 * f1 - a1 * f0
        if bad < 0:
            for i in range(6):
                if not math.isfinite(xfrc[b, i]):
                    bad = k
    return bad
