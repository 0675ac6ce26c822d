"""LuGre brush friction: parameters, steady-state closed form, Magic Formula fit (docs/lugre.md).

- :class:`LuGreParams`: the immutable parameter set of the distributed brush (dissertation
  (141)-(149), (171)); :meth:`LuGreParams.contact_law` gives the HSSTM contact law
  (:func:`hsstm_mj.tread.lugre_numba.lugre_brush`) with these values and their stiffness bound.
- :func:`steady_brush_mu`: steady state of the distributed brush under a uniform normal load with a
  constant sliding velocity along the patch (closed form, Canudas-de-Wit et al. 2003, VSD 39(3),
  with the combined-slip extension of the module ``lugre_numba``).
- :func:`fit_lugre_to_magic_formula`: non-linear least squares (172) of the brush's steady state to
  Magic Formula ``F_x(kappa)`` and ``F_y(alpha)`` curves (dissertation 5.9.1 / 7.5.3, (171)) with
  ``scipy.optimize.least_squares(method="trf")``.
- :func:`lugre_brush_reference`: plain NumPy twin of the numba kernel (tests, speed ratios).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from hsstm_mj.errors import InputError
from hsstm_mj.tire import structure_numba as sk
from hsstm_mj.tire.contact_numba import ContactLaw
from hsstm_mj.tread import lugre_numba as ln


@dataclass(frozen=True)
class LuGreParams:
    """Distributed LuGre brush, SI units.

    ``mu_c, mu_s`` Coulomb / static friction [-]; ``v_s`` Stribeck speed [m/s]; ``alpha`` Stribeck
    exponent [-] (g of (143)); ``sigma0_*`` bristle stiffness per unit normal force [1/m] (None: the
    tire file's ``k_tread / pressure``); ``sigma1_*`` bristle damping [s/m]; ``sigma2_*`` viscous
    friction [s/m]; ``r_y`` lateral / longitudinal friction ratio (``g_y = r_y g``).
    """

    mu_c: float
    mu_s: float
    v_s: float
    alpha: float
    sigma0_x: float | None = None
    sigma0_y: float | None = None
    sigma1_x: float = 0.0
    sigma1_y: float = 0.0
    sigma2_x: float = 0.0
    sigma2_y: float = 0.0
    r_y: float = 1.0

    def __post_init__(self):
        checks = {"mu_c": (self.mu_c, 0.0, 5.0, False), "mu_s": (self.mu_s, 0.0, 5.0, False),
                  "v_s": (self.v_s, 0.0, 1.0e3, False), "alpha": (self.alpha, 0.0, 10.0, False),
                  "sigma1_x": (self.sigma1_x, 0.0, 1.0e3, True),
                  "sigma1_y": (self.sigma1_y, 0.0, 1.0e3, True),
                  "sigma2_x": (self.sigma2_x, 0.0, 10.0, True),
                  "sigma2_y": (self.sigma2_y, 0.0, 10.0, True), "r_y": (self.r_y, 0.0, 5.0, False)}
        for k in ("sigma0_x", "sigma0_y"):
            if getattr(self, k) is not None:
                checks[k] = (getattr(self, k), 0.0, 1.0e7, False)
        for key, (val, lo, hi, zero_ok) in checks.items():
            ok = math.isfinite(val) and (lo <= val if zero_ok else lo < val) and val <= hi
            if not ok:
                raise InputError("LuGre parameter out of range", key=key, value=val,
                                 allowed=f"{'[' if zero_ok else '('}{lo:g}, {hi:g}]")

    @classmethod
    def default(cls) -> LuGreParams:
        """The defaults of the registered ``"lugre"`` law (``lugre_numba.DEFAULT_STRIBECK``)."""
        d = ln.DEFAULT_STRIBECK
        return cls(mu_c=d["mu_c"], mu_s=d["mu_s"], v_s=d["v_s"], alpha=d["alpha"],
                   sigma2_x=d["sigma2"], sigma2_y=d["sigma2"], r_y=d["r_y"])

    def replace(self, **values) -> LuGreParams:
        return replace(self, **values)

    def as_dict(self) -> dict:
        return asdict(self)

    def vector(self, tire_params) -> np.ndarray:
        """The kernel's ``lpar`` for a tire (:func:`hsstm_mj.tread.lugre_numba.lugre_vector`)."""
        return ln.lugre_vector(tire_params, mu_c=self.mu_c, mu_s=self.mu_s, v_s=self.v_s,
                               alpha=self.alpha, sigma0_x=self.sigma0_x, sigma0_y=self.sigma0_y,
                               sigma1_x=self.sigma1_x, sigma1_y=self.sigma1_y,
                               sigma2_x=self.sigma2_x, sigma2_y=self.sigma2_y, r_y=self.r_y)

    def contact_law(self, name: str = "lugre") -> ContactLaw:
        """A contact law object for :class:`hsstm_mj.tire.model.HsstmTire` with these values.

        Its ``max_stiffness`` and ``split_stiffness`` use these values, so the substep stays stable
        (passing a raw ``lpar`` to ``HsstmTire`` would keep the default bounds).
        """
        return ContactLaw(name, ln.lugre_brush, ln.N_STATE_LUGRE, self.vector,
                          lambda p, area: ln.lugre_max_stiffness(p, area, self.vector(p)),
                          lambda p, area: ln.lugre_split_stiffness(p, area, self.vector(p)),
                          implicit_damping=True)


def stribeck(v, mu_c: float, mu_s: float, v_s: float, alpha: float) -> np.ndarray:
    """``g(v) = mu_c + (mu_s - mu_c) exp(-|v/v_s|^alpha)``, dissertation (143) / (171)."""
    v = np.abs(np.asarray(v, dtype=float))
    return mu_c + (mu_s - mu_c) * np.exp(-(v / v_s) ** alpha)


def steady_brush_mu(p: LuGreParams, sx, sy, v_roll, length: float, sigma0=(None, None)):
    """Steady-state friction coefficients ``(F_x/F_z, F_y/F_z)`` of the distributed brush.

    Uniform normal load over a patch of length ``length`` [m], sliding velocity ``(sx, sy)`` of the
    bristle bases over the ground [m/s], constant along the patch, transport (rolling) speed
    ``v_roll = r |omega|`` [m/s]. Solving (148) along the patch with ``z(0) = 0`` gives, per
    direction ``i`` with ``theta_i = sigma0_i |s| / g_i`` and ``Z_i = v_roll / theta_i``::

        F_i / F_z = -[ g_i (s_i / |s|) (1 - psi_i) + sigma1_i s_i psi_i + sigma2_i s_i ],
        psi_i = (Z_i / L) (1 - exp(-L / Z_i))

    (Canudas-de-Wit, Tsiotras, Velenis, Basset, Gissinger 2003, eq. for the uniform load, here with
    the combined-slip rate). ``v_roll = 0`` (no transport, every bristle fully developed):
    ``psi = 0`` and ``F_i / F_z = -(g_i s_i/|s| + sigma2_i s_i)`` = the lumped steady state
    ``mu_ss(v) = g(v) sgn(v) + sigma2 v`` of (142). ``sigma0`` overrides ``p.sigma0_*`` (which
    must then not be None).
    """
    sx = np.asarray(sx, dtype=float)
    sy = np.asarray(sy, dtype=float)
    s0x = p.sigma0_x if sigma0[0] is None else sigma0[0]
    s0y = p.sigma0_y if sigma0[1] is None else sigma0[1]
    if s0x is None or s0y is None:
        raise InputError("sigma0 needed for the steady state", key="sigma0_x / sigma0_y",
                         value=None, allowed="a value in LuGreParams or the sigma0 argument")
    sabs = np.hypot(sx, sy)
    g = stribeck(sabs, p.mu_c, p.mu_s, p.v_s, p.alpha)
    res = []
    for s, s0, s1, s2, gi in ((sx, s0x, p.sigma1_x, p.sigma2_x, g),
                              (sy, s0y, p.sigma1_y, p.sigma2_y, p.r_y * g)):
        with np.errstate(divide="ignore", invalid="ignore"):
            theta = s0 * sabs / gi
            x = theta * length / np.maximum(v_roll, 1e-300)     # L / Z
            psi = np.where(x > 1e-12, -np.expm1(-x) / np.where(x > 1e-12, x, 1.0), 1.0 - 0.5 * x)
            psi = np.where(np.asarray(v_roll) > 0.0, psi, 0.0)
            direction = np.where(sabs > 0.0, s / np.where(sabs > 0.0, sabs, 1.0), 0.0)
        res.append(-(gi * direction * (1.0 - psi) + s1 * s * psi + s2 * s))
    return res[0], res[1]


def mf_contact_length(mf_params, fz: float) -> float:
    """Contact length ``2 a`` [m] of the Magic Formula tyre at load ``fz`` (its ``contact_patch``)."""
    from hsstm_mj.tread.mf_tire import MagicFormulaTire
    return 2.0 * MagicFormulaTire(mf_params).contact_patch(float(fz))[0]


@dataclass(frozen=True)
class LuGreFit:
    """Result of :func:`fit_lugre_to_magic_formula`.

    ``params`` (with the fitted ``sigma0_*``); ``kappa``, ``alpha`` [rad] the sample points;
    ``mf_x``, ``mf_y`` and ``brush_x``, ``brush_y`` the friction coefficients ``F/F_z`` of the MF and
    of the fitted brush there; ``rms_x``, ``rms_y`` [-] RMS differences; ``max_x``, ``max_y``
    [-] largest; ``length`` [m] the contact length used; ``speed`` [m/s].
    """

    params: LuGreParams
    kappa: np.ndarray
    alpha: np.ndarray
    mf_x: np.ndarray
    mf_y: np.ndarray
    brush_x: np.ndarray
    brush_y: np.ndarray
    rms_x: float
    rms_y: float
    max_x: float
    max_y: float
    length: float
    speed: float
    cost: float


def brush_slip_curves(p: LuGreParams, kappa, alpha, speed: float, length: float):
    """Steady ``F_x/F_z`` at pure ``kappa`` and ``F_y/F_z`` at pure ``alpha`` [rad] (MF ISO-W signs).

    Longitudinal: the bases slide at ``s_x = -kappa V`` and travel at ``V (1 + kappa)``; lateral
    (free rolling): ``s_y = V tan(alpha)`` (alpha = atan(V_sy / V_x), docs/magic_formula.md), ``V``.
    """
    kappa = np.asarray(kappa, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    fx, _ = steady_brush_mu(p, -kappa * speed, 0.0 * kappa, speed * np.abs(1.0 + kappa), length)
    _, fy = steady_brush_mu(p, 0.0 * alpha, speed * np.tan(alpha), speed + 0.0 * alpha, length)
    return fx, fy


#: upper bound of the viscous term in the fit [s/m]: the MF curves at one speed cannot separate
#: sigma2 v from the Stribeck decay, and a large sigma2 extrapolates to unphysical friction at speed
SIGMA2_MAX = 0.01


def fit_lugre_to_magic_formula(mf_params, fz: float, *, speed: float = 5.0,
                               kappa_max: float = 0.3, alpha_max_deg: float = 12.0,
                               n_points: int = 61, length: float | None = None,
                               sigma1: float = 0.0) -> LuGreFit:
    """Fit the brush's steady state to the MF pure-slip curves at one load (dissertation (171)).

    Minimises (172) ``sum (F_brush/F_z - F_MF/F_z)^2`` over ``kappa`` in ``[-kappa_max, kappa_max]``
    and ``alpha`` in ``[-alpha_max, alpha_max]`` (``n_points`` each) at ``speed`` with
    ``scipy.optimize.least_squares(method="trf")`` and bounds; the unknowns are ``mu_c, mu_s, v_s,
    alpha, sigma0_x, sigma0_y, sigma2, r_y`` (``sigma2_y = sigma2_x``; ``sigma1`` held, it only
    weighs the transient). ``length``: contact length (default the MF tyre's ``2 a`` at ``fz``).

    The fitted ``sigma0`` is the *whole tyre's* slip stiffness seen as a brush on a rigid carcass;
    on the HSSTM structure the belt and sidewalls add compliance, so keep the tire file's
    ``sigma0`` there (docs/lugre.md) and use the fit for ``g``.
    """
    from hsstm_mj.tread.magic_formula import evaluate

    L = mf_contact_length(mf_params, fz) if length is None else float(length)
    kappa = np.linspace(-kappa_max, kappa_max, n_points)
    alpha = np.radians(np.linspace(-alpha_max_deg, alpha_max_deg, n_points))
    z = np.zeros(n_points)
    mf_x = evaluate(mf_params, fz + z, kappa, z, vx=speed + z, limits="clip").Fx / fz
    mf_y = evaluate(mf_params, fz + z, z, alpha, vx=speed + z, limits="clip").Fy / fz
    peak = max(np.abs(mf_x).max(), np.abs(mf_y).max())
    kx = np.abs(np.gradient(mf_x, kappa)[n_points // 2])
    ky = np.abs(np.gradient(mf_y, alpha)[n_points // 2])
    # brush small-slip stiffness: dF/dkappa / F_z = sigma0 L / 2 (uniform load)
    x0 = np.array([0.8 * peak, peak, 1.0, 1.0, 2.0 * kx / L, 2.0 * ky / L, 1e-3, 1.0])
    lo = np.array([0.05, 0.05, 1e-3, 0.2, 1.0, 1.0, 0.0, 0.2])
    hi = np.array([3.0, 3.0, 50.0, 5.0, 1e5, 1e5, SIGMA2_MAX, 5.0])

    def make(q):
        return LuGreParams(mu_c=q[0], mu_s=q[1], v_s=q[2], alpha=q[3], sigma0_x=q[4],
                           sigma0_y=q[5], sigma1_x=sigma1, sigma1_y=sigma1, sigma2_x=q[6],
                           sigma2_y=q[6], r_y=q[7])

    def resid(q):
        bx, by = brush_slip_curves(make(q), kappa, alpha, speed, L)
        return np.concatenate([bx - mf_x, by - mf_y])

    sol = least_squares(resid, np.clip(x0, lo, hi), bounds=(lo, hi), method="trf",
                        x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=5000)
    p = make(sol.x)
    bx, by = brush_slip_curves(p, kappa, alpha, speed, L)
    return LuGreFit(params=p, kappa=kappa, alpha=alpha, mf_x=mf_x, mf_y=mf_y, brush_x=bx,
                    brush_y=by, rms_x=float(np.sqrt(np.mean((bx - mf_x) ** 2))),
                    rms_y=float(np.sqrt(np.mean((by - mf_y) ** 2))),
                    max_x=float(np.abs(bx - mf_x).max()), max_y=float(np.abs(by - mf_y).max()),
                    length=L, speed=float(speed), cost=float(sol.cost))


def lugre_brush_reference(tips: np.ndarray, state: np.ndarray, rows: np.ndarray,
                          lpar: np.ndarray, dt: float) -> np.ndarray:
    """NumPy twin of :func:`hsstm_mj.tread.lugre_numba.lugre_brush` (vectorised over the tips).

    Same equations (module docstring of ``lugre_numba``); updates ``state[rows]`` in place and
    returns the ``(n, N_OUTCOL)`` output array.
    """
    from hsstm_mj.tire.contact_reference import (friction_load, normal_and_basis,
                                                 write_contact_rows)
    n = tips.shape[0]
    out = np.zeros((n, sk.N_OUTCOL))
    gap, nrm, area, fn, t1, t2 = normal_and_basis(tips, lpar)
    vel = tips[:, sk.T_VEL:sk.T_VEL + 3]
    on = fn > 0.0
    out[:, sk.O_GAP] = gap
    state[rows[~on]] = 0.0
    have = (state[rows, ln.LS_HAVE] > 0.0) & (dt > 0.0)
    vel = np.where(have[:, None], (tips[:, 0:3] - state[rows, ln.LS_POS:ln.LS_POS + 3])
                   / (dt if dt > 0.0 else 1.0), vel)        # slip from the tip's displacement
    s1 = np.einsum("ij,ij->i", vel, t1)
    s2 = np.einsum("ij,ij->i", vel, t2)
    sabs = np.hypot(s1, s2)
    g = stribeck(sabs, lpar[ln.LG_MUC], lpar[ln.LG_MUS], lpar[ln.LG_VS], lpar[ln.LG_ALPHA])
    zw = state[rows, 0:3]
    res = []
    for t, s, gi, s0, s1c, s2c in ((t1, s1, g, lpar[ln.LG_S0X], lpar[ln.LG_S1X], lpar[ln.LG_S2X]),
                                   (t2, s2, lpar[ln.LG_RY] * g, lpar[ln.LG_S0Y], lpar[ln.LG_S1Y],
                                    lpar[ln.LG_S2Y])):
        z = np.einsum("ij,ij->i", zw, t)
        theta = s0 * sabs / gi
        if dt > 0.0:
            x = theta * dt
            phi = np.where(x < 1e-8, 1.0 - 0.5 * x, -np.expm1(-x) / np.where(x < 1e-8, 1.0, x))
            z = z * np.exp(-x) + s * dt * phi
        res.append((z, s0 * z + s1c * (s - theta * z) + s2c * s))
    (z1, m1), (z2, m2) = res
    znew = z1[:, None] * t1 + z2[:, None] * t2
    state[rows[on], 0:3] = znew[on]
    if dt > 0.0:
        state[rows[on], ln.LS_POS:ln.LS_POS + 3] = tips[on, 0:3]
        state[rows[on], ln.LS_HAVE] = 1.0
    fe = friction_load(tips, lpar)
    f1 = -m1 * fe
    f2 = -m2 * fe
    write_contact_rows(out, on, fn, f1, f2, t1, t2, nrm, area, tips[:, 0:3] - gap[:, None] * nrm,
                       lpar[ln.LG_CPEN] * area)
    return out
