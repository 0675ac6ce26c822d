"""Single-wheel terramechanics rig in MuJoCo (dissertation 6.4 and 8.2; SPEC sections 0, 6).

``models/single_wheel_rig/scene.xml``: a carriage on a longitudinal slide driven at a set speed; a
vertical slide carrying the normal load (dead weight, or active load control holding the measured
wheel load at the target); a toe joint (slip angle, +/-25 deg) and a camber joint (0-6 deg), each
locked at a value or scripted over time; the wheel hinge driven by a spindle torque from a PID that
holds a commanded slip (dissertation (199)), by a wheel-speed servo, or left free (towed).

A run is one or more *passes* over one shared terrain (so the second pass meets the first pass's
rut). Each pass: the wheel is lowered onto the soil and settles at zero speed (``settle_s``), the
carriage accelerates (``accel_s``) to its speed, then runs at constant speed. Steady-state metrics are
means over the last ``steady_fraction`` of the constant-speed phase.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hsstm_mj.analysis import plots
from hsstm_mj.coupling.hook import TireCoupling
from hsstm_mj.coupling.interface import SLIP_SPEED_EPS
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.paths import MODELS_DIR
from hsstm_mj.rigs import hsstm_monitor_numba as hm
from hsstm_mj.rigs import hsstm_rig_fast, mf_rig_fast, single_wheel_fast
from hsstm_mj.rigs import rig_control_numba as rig_control
from hsstm_mj.run import write_npz_deterministic
from hsstm_mj.scenario import Channel, FreeTable, Param, RunResult, Scenario
from hsstm_mj.soil.params import load_soil
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.terrain.hfield import HFieldMirror
from hsstm_mj.tread.relaxation import (CHIRP_DURATIONS_S, CHIRP_FREQUENCIES_HZ,
                                       estimate_relaxation_length)
from hsstm_mj.wheel.rigid import RigidWheel, RigidWheelParams

SLIP_LIMIT = 0.95  # |commanded slip| allowed by the rig's controllers
TOE_LIMIT_DEG = 25.0
CAMBER_RANGE_DEG = (0.0, 6.0)
SCHEDULES = ("constant", "steps", "ramp")
ANGLE_SCHEDULES = SCHEDULES + ("chirp",)
TIRE_MODELS = ("rigid", "magic_formula", "hsstm")
#: defaults of the HSSTM-only [wheel] options (any other value needs wheel.model = "hsstm")
HSSTM_OPTION_DEFAULTS = {"pressure_pa": 0.0, "tread_tips_circ": 0, "tread_tips_lat": 0,
                   "substep_scale": 1.0}


def schedule_value(kind: str, value: float, values: list, step_s: float, t: float,
                   t0: float, t1: float) -> float:
    """A scripted command: ``constant``; ``steps``: a staircase of ``values`` (``step_s`` each);
    ``ramp``: piecewise linear through ``values`` spread evenly between ``t0`` and ``t1`` (so
    ``[-0.3, 0.3, -0.3]`` sweeps up and back down); ``chirp``: the stepped-frequency sine of the
    transient cornering test (0.2-5 Hz, dissertation Figure 28) with amplitude ``value``."""
    if kind == "constant":
        return value
    if kind == "steps":
        k = min(int(max(t - t0, 0.0) // step_s), len(values) - 1)
        return values[k]
    if kind == "chirp":  # scalar form of hsstm_mj.tread.relaxation.chirp_slip_angle
        tau = t - t0
        start = 0.0
        for f, d in zip(CHIRP_FREQUENCIES_HZ, CHIRP_DURATIONS_S):
            if start <= tau < start + d:
                return value * math.sin(2.0 * math.pi * f * (tau - start))
            start += d
        return 0.0
    u = min(max((t - t0) / max(t1 - t0, 1e-9), 0.0), 1.0) * (len(values) - 1)
    k = min(int(u), len(values) - 2)
    return values[k] + (u - k) * (values[k + 1] - values[k])


def plot_force_slip_loops(path: Path, cases: list[tuple[str, dict]]) -> None:
    """F_x against slip ratio and F_y, M_z, M_x against slip angle (hysteresis loops), one curve per
    case; ``cases`` = ``[(label, channels)]`` with :class:`~hsstm_mj.scenario.Channel` values."""
    fig, axes = plots.new_figure(2, 2, figsize=(10, 7.5))
    for label, ch in cases:
        v = ch["speed"].values
        run = v > 0.9 * v.max()  # the constant-speed phase (slip angles are undefined at rest)
        kappa = ch["slip_ratio"].values[run]
        alpha = np.degrees(ch["slip_angle"].values[run])
        axes[0, 0].plot(kappa * 100, ch["Fx"].values[run], lw=1, label=label)
        axes[0, 1].plot(alpha, ch["Fy"].values[run], lw=1, label=label)
        axes[1, 0].plot(alpha, ch["Mz"].values[run], lw=1, label=label)
        axes[1, 1].plot(alpha, ch["Mx"].values[run], lw=1, label=label)
    for ax, (xl, yl) in zip(axes.flat, [("slip ratio kappa [%]", "F_x [N]"),
                                        ("slip angle alpha [deg] (ISO-W)", "F_y [N]"),
                                        ("slip angle alpha [deg] (ISO-W)", "M_z [N m]"),
                                        ("slip angle alpha [deg] (ISO-W)", "M_x [N m]")]):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Force-slip loops (W-axis at the contact centre)")
    plots.save(fig, path)


@dataclass
class PassResult:
    metrics: dict
    channels: dict
    field: dict
    #: HSSTM tire outputs of the pass (belt deflection, contact tips, grid pressure patch): arrays
    hsstm: dict | None = None
    #: wall time of the pass's time stepping [s] (for the run summary, not a metric)
    stepping_wall_s: float = 0.0


class HsstmPassMonitor:
    """Diagnostics of the HSSTM tire over a pass's steady window, updated after every rig step.

    - **Contact chatter**: a tread tip *enters* contact when it is loaded at the end of a step
      and was not at the end of the previous one. The entry is *chatter* when the tip was last
      loaded less than one tip pitch of wheel rotation earlier (``2 pi / (N_seg n_circ)``, 3 deg
      for the LTX): it lost and regained contact before the tread moved on by one tip, i.e. it
      bounced. Smooth rolling gives one entry per tip per passage and no chatter. Reported: the
      fraction of entries that are chatter, and the *chatter load*: the normal force those tips
      carry at their re-entries, summed over the window, over the normal force of all tips summed
      over the window (a tread edge grazing the ramp at the edge of a rut counts, but carries
      almost nothing). Entries after a longer interruption within the same passage (less than
      half a revolution) are counted apart as *re-contacts*.
    - **Tip velocity consistency**: for tips in contact at the end of two consecutive steps, the
      velocity the contact law received along the tip's ``e_t`` against the tip's displacement
      over the step divided by the step, rms over tips and steps. The soil's shear displacement is
      the time integral of that velocity, so a bias here (contact masses whose velocity jitters or
      lags their motion) shows directly as a wrong shear build-up.
    - **Belt deflection** in the contact-fixed frame: the radial and lateral deflections of the
      belt masses (:meth:`~hsstm_mj.tire.model.HsstmTire.belt_deflection`) averaged over the window
      in ``n_seg`` bins of the angle from the downward vertical, per lateral mass column.
    """

    def __init__(self, tire, t_start: float, sample_every: int = 5):
        lay = tire.layout
        self.tire = tire
        self.t_start = t_start
        self.every = sample_every
        self.n_bins = lay.n_seg
        nt = lay.n_mass * lay.n_tip
        self.loaded = np.zeros(nt, dtype=bool)
        self.last_phi = np.full(nt, -np.inf)
        self.last_pos = np.zeros((nt, 3))
        self.acc = np.zeros(hm.N_ACC)
        self.phi = 0.0
        self.pitch = 2.0 * math.pi / (lay.n_seg * tire.params.n_tread_circ)
        self.k = 0
        self.sum_r = np.zeros((self.n_bins, lay.n_elm))
        self.sum_y = np.zeros((self.n_bins, lay.n_elm))
        self.count = np.zeros((self.n_bins, lay.n_elm))

    def update(self, t: float, omega: float, dt: float) -> None:
        """After a rig step at time ``t`` with wheel spin rate ``omega`` [rad/s]: the contact
        counters by :func:`hsstm_mj.rigs.hsstm_monitor_numba.monitor_step`, the belt profile."""
        self.phi += abs(omega) * dt
        tire = self.tire
        n = int(np.count_nonzero(tire.cand)) * tire.layout.n_tip
        hm.monitor_step(tire._tips, tire._out, tire._rows, n, self.phi, dt, self.pitch,
                        t >= self.t_start, self.loaded, self.last_phi, self.last_pos, self.acc)
        self._sample_belt(t)

    def update_reference(self, t: float, omega: float, dt: float) -> None:
        """NumPy reference of :meth:`update` (from :meth:`HsstmTire.contact_tips`)."""
        self.phi += abs(omega) * dt
        tips = self.tire.contact_tips()
        rows = tips["rows"]
        now = np.zeros_like(self.loaded)
        now[rows] = True
        if t >= self.t_start:
            a = self.acc
            both = self.loaded[rows]
            if both.any():
                e_t = tips["e_t"][both]
                moved = ((tips["positions"][both] - self.last_pos[rows[both]]) * e_t).sum(axis=1)
                law = (tips["velocities"][both] * e_t).sum(axis=1)
                a[hm.A_SQ_ERR] += float(np.sum((law - moved / dt) ** 2))
                a[hm.A_N_ERR] += int(both.sum())
            entered = now & ~self.loaded
            since = self.phi - self.last_phi
            a[hm.A_ENTRIES] += int(entered.sum())
            bounced = entered & (since < self.pitch)
            a[hm.A_CHATTER] += int(np.count_nonzero(bounced))
            a[hm.A_CHATTER_FORCE] += float(tips["normal_force"][bounced[rows]].sum())
            a[hm.A_TOTAL_FORCE] += float(tips["normal_force"].sum())
            a[hm.A_RECONTACTS] += int(np.count_nonzero(entered & (since >= self.pitch)
                                                       & (since < math.pi)))
        self.last_phi[now] = self.phi
        self.last_pos[rows] = tips["positions"]
        self.loaded = now
        self._sample_belt(t, self.sample_reference)

    def _sample_belt(self, t: float, sample=None) -> None:
        """Every ``sample_every`` steps of the window: the belt deflection into the angle bins."""
        if t >= self.t_start:
            if self.k % self.every == 0:
                (sample or self.sample)()
            self.k += 1

    def sample_reference(self) -> None:
        """NumPy reference of :meth:`sample` (from :meth:`HsstmTire.belt_deflection`)."""
        d = self.tire.belt_deflection()
        b = np.rint((d["angle_rad"] + math.pi) / (2.0 * math.pi / self.n_bins)).astype(int) \
            % self.n_bins
        cols = np.broadcast_to(np.arange(b.shape[1]), b.shape)
        np.add.at(self.sum_r, (b, cols), d["radial_m"])
        np.add.at(self.sum_y, (b, cols), d["lateral_m"])
        np.add.at(self.count, (b, cols), 1.0)

    def sample(self) -> None:
        """Add the belt deflection at the end of the last step to the angle bins."""
        tire = self.tire
        hm.sample_belt(tire.x, *tire.rim_end, tire.params.belt_radius, tire.layout.ylat,
                       self.n_bins, self.sum_r, self.sum_y, self.count)

    def metrics(self) -> dict:
        prof = self.profile()
        a = self.acc
        entries = a[hm.A_ENTRIES]
        return {"contact_entries": float(entries),
                "contact_chatter_fraction": float(a[hm.A_CHATTER] / max(entries, 1.0)),
                "contact_chatter_load": float(a[hm.A_CHATTER_FORCE]
                                              / max(a[hm.A_TOTAL_FORCE], 1e-30)),
                "contact_recontact_fraction": float(a[hm.A_RECONTACTS] / max(entries, 1.0)),
                "tip_velocity_error_rms_m_per_s": math.sqrt(a[hm.A_SQ_ERR]
                                                            / max(a[hm.A_N_ERR], 1.0)),
                "belt_radial_deflection_max_m": float(np.nanmax(prof["belt_radial_mean_m"]))
                if np.any(self.count) else float("nan")}

    def profile(self) -> dict:
        """Window means: ``belt_angle_rad`` (bin centres, 0 = bottom, + = front), and
        ``belt_radial_mean_m`` / ``belt_lateral_mean_m`` of shape ``(n_bins, n_elm)`` (NaN where no
        mass passed)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(self.count > 0, self.sum_r / self.count, np.nan)
            y = np.where(self.count > 0, self.sum_y / self.count, np.nan)
        ang = -math.pi + 2.0 * math.pi / self.n_bins * np.arange(self.n_bins)
        return {"belt_angle_rad": ang, "belt_radial_mean_m": r, "belt_lateral_mean_m": y}


def hsstm_end_outputs(tire, terrain, monitor: HsstmPassMonitor) -> tuple[dict, dict]:
    """Arrays of the HSSTM tire at the end of a pass and its contact field for the stress plots.

    Returns ``(arrays, field)``: ``arrays`` holds the window-mean belt deflection
    (:meth:`HsstmPassMonitor.profile`), the end snapshot ``belt_end_angle_rad``,
    ``belt_end_radial_m``, ``belt_end_lateral_m`` (``(n_seg, n_elm)``), the contact tips
    ``tip_xw_m``, ``tip_yw_m`` (W-axis coordinates from the wheel centre's ground projection),
    ``tip_pressure_pa``, ``tip_shear_x_pa`` (along x_W, + = forward), ``tip_shear_y_pa``, and the
    grid's pressure patch ``grid_x_m``, ``grid_y_m``, ``grid_p_pa`` (world, node values: covered
    fraction x pressure); ``field`` has the rig's contact-field keys (theta, pressure, shear, x, y).
    """
    arrays = dict(monitor.profile())
    d = tire.belt_deflection()
    arrays.update({"belt_end_angle_rad": d["angle_rad"], "belt_end_radial_m": d["radial_m"],
                   "belt_end_lateral_m": d["lateral_m"]})
    c, ey = tire.rim_end
    ey = ey / np.linalg.norm(ey)
    xc = np.cross(ey, [0.0, 0.0, 1.0])
    xc /= np.linalg.norm(xc)
    zc = np.cross(xc, ey)
    tips = tire.contact_tips()
    rel = tips["points"] - c[None, :]
    arrays.update({"tip_xw_m": rel @ xc, "tip_yw_m": rel @ ey, "tip_pressure_pa": tips["pressure"],
                   "tip_shear_x_pa": tips["shear"] @ xc, "tip_shear_y_pa": tips["shear"] @ ey})
    reach = 0.6 * tire.params.unloaded_radius
    xs, ys, p = terrain.sample("p", c[0] - reach, c[0] + reach, c[1] - reach, c[1] + reach)
    arrays.update({"grid_x_m": xs, "grid_y_m": ys, "grid_p_pa": p})
    field = {"theta": np.arctan2(rel @ xc, -(rel @ zc)), "pressure": tips["pressure"],
             "shear": arrays["tip_shear_x_pa"], "x": tips["points"][:, 0],
             "y": tips["points"][:, 1], "sinkage": np.zeros(len(tips["pressure"]))}
    return arrays, field


def plot_hsstm_outputs(out_dir: Path, arrays: dict, title: str, suffix: str = "") -> None:
    """``belt_deflection<suffix>.png`` (radial and lateral belt deflection against the angle from the
    bottom, window mean per lateral column and end snapshot) and ``contact_pressure_map<suffix>.png``
    (tread-tip pressures in the W-axis frame, and the grid's node pressure)."""
    ang = np.degrees(arrays["belt_angle_rad"])
    fig, axes = plots.new_figure(2, 1, figsize=(9, 7), sharex=True)
    ne = arrays["belt_radial_mean_m"].shape[1]
    for j in range(ne):
        line, = axes[0].plot(ang, arrays["belt_radial_mean_m"][:, j] * 1e3, lw=1.2,
                             label=f"column {j + 1}/{ne} (window mean)")
        e = np.degrees(arrays["belt_end_angle_rad"][:, j])
        o = np.argsort(e)
        axes[0].plot(e[o], arrays["belt_end_radial_m"][o, j] * 1e3, ".", ms=3,
                     color=line.get_color())
        axes[1].plot(ang, arrays["belt_lateral_mean_m"][:, j] * 1e3, lw=1.2, color=line.get_color())
    axes[0].set_ylabel("radial deflection r_b - r [mm]")
    axes[1].set_ylabel("lateral deflection [mm]")
    axes[1].set_xlabel("angle from the bottom [deg] (+ = front)")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"{title}: belt deflection (lines: steady window mean, dots: end)")
    plots.save(fig, out_dir / f"belt_deflection{suffix}.png")
    fig, axes = plots.new_figure(1, 2, figsize=(12, 4.8))
    if len(arrays["tip_pressure_pa"]):
        sc_ = axes[0].scatter(arrays["tip_xw_m"] * 100, arrays["tip_yw_m"] * 100,
                              c=arrays["tip_pressure_pa"] / 1e3, marker="s", s=30, cmap="viridis",
                              vmin=0.0)
        fig.colorbar(sc_, ax=axes[0], label="normal stress [kPa]")
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("x_W from the wheel centre [cm] (+ = heading)")
    axes[0].set_ylabel("y_W [cm]")
    axes[0].set_title("tread tips in contact")
    xs, ys, p = arrays["grid_x_m"], arrays["grid_y_m"], arrays["grid_p_pa"]
    im = axes[1].pcolormesh(xs, ys, p.T / 1e3, shading="auto", cmap="viridis", vmin=0.0)
    fig.colorbar(im, ax=axes[1], label="node pressure x covered fraction [kPa]")
    axes[1].set_aspect("equal")
    axes[1].set_xlabel("x [m]")
    axes[1].set_ylabel("y [m]")
    axes[1].set_title("terrain grid under the tire")
    fig.suptitle(f"{title}: contact pressure at the end of the pass")
    plots.save(fig, out_dir / f"contact_pressure_map{suffix}.png")


class SingleWheelRigScenario(Scenario):
    """A tire model (rigid wheel, Magic Formula, HSSTM) in the single-wheel rig, on deformable soil
    or rigid ground."""

    kind = "single_wheel_rig"
    SCHEMA = {
        "soil": {"name": Param("medium_sandy_loam_t18", doc="soil parameter set (data/soils)")},
        "wheel": {
            "model": Param("rigid", choices=TIRE_MODELS),
            "tire": Param("reference_tire_tvd3", doc="tire file (data/tires): a .tir for "
                                                     "magic_formula, a .toml for hsstm; radius and "
                                                     "width come from it"),
            "radius_m": Param(0.6225, "m", lo=0.05, hi=2.0),
            "width_m": Param(0.305, "m", lo=0.02, hi=2.0),
            "mass_kg": Param(60.0, "kg", lo=0.5, hi=2000.0),
            "bulldozing": Param(True),
            "contact_law": Param("", doc="HSSTM tread contact law (a registered name, e.g. 'lugre'; "
                                         "'' = the tire file's contact.law)"),
            "stress_distribution": Param("local", choices=("local", "wong_reece"),
                                         doc="rigid wheel: node pressure-sinkage (peak at the "
                                             "bottom) or Wong-Reece's theta_m-shifted distribution"),
            "pressure_pa": Param(0.0, "Pa", lo=0.0, hi=1.0e6,
                                 doc="HSSTM inflation pressure (0 = the tire file's); the reference "
                                     "shape stays the file's inflated shape"),
            "tread_tips_circ": Param(0, lo=0, hi=16, doc="HSSTM tread tips per belt mass around "
                                                         "the circumference (0 = the tire file's)"),
            "tread_tips_lat": Param(0, lo=0, hi=16, doc="HSSTM tread tips per belt mass across the "
                                                        "tread (0 = the tire file's)"),
            "substep_scale": Param(1.0, "-", lo=0.01, hi=1.0,
                                   doc="HSSTM: factor on the structure's stable substep h_max "
                                       "(< 1: more substeps per step, for convergence checks)"),
        },
        "terrain": {
            "spacing_m": Param(0.01, "m", lo=0.001, hi=0.1),
            "width_m": Param(1.0, "m", lo=0.02, hi=50.0, doc="strip width across the first pass"),
            "length_m": Param(0.0, "m", lo=0.0, hi=1e4,
                              doc="strip length (0 = long enough for every pass)"),
            "tile_nodes": Param(32, lo=4, hi=1024),
            "deformable": Param(True, doc="false: rigid flat ground (no soil)"),
        },
        "rig": {
            "speed_m_per_s": Param(0.5, "m/s", lo=0.0, hi=30.0),
            "load_n": Param(4000.0, "N", lo=0.0, hi=1e6, lo_open=True),
            "load_mode": Param("dead_weight", choices=("dead_weight", "active")),
            "load_kp": Param(2.0, "-", lo=0.0, hi=100.0, doc="active load: proportional gain"),
            "load_ki": Param(20.0, "1/s", lo=0.0, hi=1e4, doc="active load: integral gain"),
            "settle_s": Param(1.0, "s", lo=0.0, hi=100.0),
            "vertical_damping_n_s_per_m": Param(3000.0, "N s/m", lo=0.0, hi=1e7,
                                                doc="rig damper on the vertical slide"),
            "accel_s": Param(0.5, "s", lo=0.0, hi=100.0),
            "steady_fraction": Param(0.4, "-", lo=0.05, hi=1.0),
        },
        "slip": {
            "control": Param("pid", choices=("pid", "speed_servo", "free")),
            "definition": Param("terra", choices=("terra", "vd"),
                                doc="terra: i = 1 - V/(R w); vd: kappa = (R w - V)/|V|"),
            "command": Param("constant", choices=SCHEDULES),
            "value": Param(0.1, "-", lo=-SLIP_LIMIT, hi=SLIP_LIMIT),
            "values": Param([0.0, 0.2], "-"),
            "step_s": Param(2.0, "s", lo=0.01, hi=1e4),
            "pid_kp": Param(3.0, "N m per (N m) per unit slip", lo=0.0, hi=1e4,
                            doc="times W R: torque gain per unit slip error"),
            "pid_ki": Param(30.0, "1/s", lo=0.0, hi=1e5),
            "pid_kd": Param(0.0, "s", lo=0.0, hi=100.0),
            "servo_gain_nms": Param(0.0, "N m s/rad", lo=0.0, hi=1e7,
                                    doc="wheel-speed servo gain (0 = 2000 W R / (V/R))"),
        },
        "toe": {
            "command": Param("constant", choices=ANGLE_SCHEDULES),
            "angle_deg": Param(0.0, "deg", lo=-TOE_LIMIT_DEG, hi=TOE_LIMIT_DEG),
            "values_deg": Param([0.0, 0.0], "deg"),
            "step_s": Param(2.0, "s", lo=0.01, hi=1e4),
        },
        "camber": {
            "command": Param("constant", choices=SCHEDULES),
            "angle_deg": Param(0.0, "deg", lo=CAMBER_RANGE_DEG[0], hi=CAMBER_RANGE_DEG[1]),
            "values_deg": Param([0.0, 0.0], "deg"),
            "step_s": Param(2.0, "s", lo=0.01, hi=1e4),
        },
        "passes": {
            "count": Param(1, lo=1, hi=20),
            "distance_m": Param(3.0, "m", lo=0.01, hi=1e4, doc="constant-speed distance per pass"),
            "start_x_m": Param([0.0], "m"),
            "start_y_m": Param([0.0], "m"),
            "heading_deg": Param([0.0], "deg", doc="direction of travel of each pass"),
            "profile_x_m": Param([], "m", doc="stations x = const of rut cross-section profiles "
                                              "(height along y); with neither list given, one "
                                              "station across the middle of the first pass's run"),
            "profile_y_m": Param([], "m", doc="stations y = const of rut cross-section profiles "
                                              "(height along x): across a rut running along y"),
        },
        "output": {
            "field_at_end": Param(True, doc="record the contact stress field at the end of each pass"),
        },
        "road": FreeTable(doc="rigid road surface (docs/roads.md); needs terrain.deformable = false"),
    }

    def __init__(self, cfg: dict, source: str):
        super().__init__(cfg, source)
        self._validate_lists(source)
        w = cfg["wheel"]
        deformable = cfg["terrain"]["deformable"]
        self.soil = load_soil(cfg["soil"]["name"]) if deformable else None
        self.wheel_params = RigidWheelParams(radius_m=w["radius_m"], width_m=w["width_m"],
                                             bulldozing=w["bulldozing"],
                                             stress_distribution=w["stress_distribution"])
        self.mf_params = None
        self.hsstm_params = None
        if w["contact_law"] and w["model"] != "hsstm":
            raise InputError("a tread contact law is chosen for the HSSTM tire only", source=source,
                             key="wheel.contact_law", value=w["contact_law"],
                             allowed="'' unless wheel.model = hsstm")
        if w["model"] == "hsstm":
            from hsstm_mj.tire.params import load_tire

            if deformable and w["contact_law"]:
                raise InputError("on deformable soil the HSSTM tread uses the soil contact law",
                                 source=source, key="wheel.contact_law", value=w["contact_law"],
                                 allowed="'' with terrain.deformable = true")
            self.hsstm_params = self._hsstm_params(load_tire(w["tire"]), source)
            self.radius_m = float(self.hsstm_params.unloaded_radius)
            self.width_m = float(self.hsstm_params.belt_width)
        elif w["model"] == "magic_formula":
            from hsstm_mj.tread.magic_formula import MFParameters

            if deformable:
                raise InputError("the Magic Formula tire runs on rigid ground only",
                                 source=source, key="terrain.deformable", value=True,
                                 allowed="false with wheel.model = magic_formula")
            self.mf_params = MFParameters.from_tir(self._tire_file(w["tire"], source))
            self.radius_m = float(self.mf_params.UNLOADED_RADIUS)
            self.width_m = float(self.mf_params.WIDTH)
        else:
            self.radius_m, self.width_m = w["radius_m"], w["width_m"]
        if w["model"] != "hsstm":
            for key in ("pressure_pa", "tread_tips_circ", "tread_tips_lat", "substep_scale"):
                if w[key] != HSSTM_OPTION_DEFAULTS[key]:
                    raise InputError("an HSSTM tire option", source=source, key=f"wheel.{key}",
                                     value=w[key], allowed=f"{HSSTM_OPTION_DEFAULTS[key]} unless "
                                                           "wheel.model = hsstm")
        strip = cfg["terrain"]["width_m"]
        if strip < self.width_m:
            raise InputError(f"the {w['model']} tire ({self.width_m:g} m wide) is wider than the "
                             "terrain strip", source=source, key="terrain.width_m", value=strip,
                             allowed=f">= {self.width_m:g} m")
        self.terrain = self._make_terrain()
        self.make_tire().check_terrain(self.terrain)

    def _hsstm_params(self, p, source: str):
        """The tire file's parameters with the scenario's HSSTM overrides (pressure, tread tips)."""
        w = self.cfg["wheel"]
        changes = {}
        if w["pressure_pa"]:
            changes["pressure"] = float(w["pressure_pa"])
        if w["tread_tips_circ"]:
            changes["n_tread_circ"] = int(w["tread_tips_circ"])
        if w["tread_tips_lat"]:
            changes["n_tread_lat"] = int(w["tread_tips_lat"])
        if not changes:
            return p
        try:
            return p.replace(**changes)
        except InputError as exc:
            raise InputError(f"tire override rejected: {exc}", source=source, key="wheel",
                             value=changes) from exc

    @staticmethod
    def _tire_file(name: str, source: str) -> Path:
        from hsstm_mj.paths import TIRES_DIR

        p = Path(name)
        for cand in (p, TIRES_DIR / name, TIRES_DIR / f"{name}.tir"):
            if cand.is_file():
                return cand
        raise InputError("no such tire property file", source=source, key="wheel.tire", value=name,
                         allowed=", ".join(sorted(q.stem for q in TIRES_DIR.glob("*.tir"))))

    def make_tire(self):
        """A fresh tire model of the configured kind (the same interface for every model)."""
        if self.hsstm_params is not None:
            if self.soil is not None:
                from hsstm_mj.tire.soil_contact import SoilTire

                tire = SoilTire(self.hsstm_params, bulldozing=self.cfg["wheel"]["bulldozing"])
            else:
                import hsstm_mj.tread.lugre_numba  # noqa: F401 - registers the "lugre" contact law
                from hsstm_mj.tire.model import HsstmTire

                tire = HsstmTire(self.hsstm_params,
                                 contact_law=self.cfg["wheel"]["contact_law"] or None)
            tire.h_max *= self.cfg["wheel"]["substep_scale"]
            return tire
        if self.mf_params is not None:
            from hsstm_mj.tread.mf_tire import MagicFormulaTire

            return MagicFormulaTire(self.mf_params)
        return RigidWheel(self.wheel_params, name="wheel")

    # ------------------------------------------------------------------ configuration
    def _validate_lists(self, source):
        c = self.cfg
        n = c["passes"]["count"]
        for key in ("start_x_m", "start_y_m", "heading_deg"):
            v = c["passes"][key]
            if len(v) not in (1, n) or not all(isinstance(x, (int, float)) for x in v):
                raise InputError("needs one number or one per pass", source=source,
                                 key=f"passes.{key}", value=v, allowed=f"1 or {n} numbers")
        for sec in ("slip",):
            vals = c[sec]["values"]
            if c[sec]["command"] != "constant":
                if len(vals) < (1 if c[sec]["command"] == "steps" else 2) or any(
                        not isinstance(x, (int, float)) or abs(x) > SLIP_LIMIT for x in vals):
                    raise InputError("slip command values out of the rig's range", source=source,
                                     key="slip.values", value=vals,
                                     allowed=f"numbers in [-{SLIP_LIMIT}, {SLIP_LIMIT}]")
        for sec, lo, hi in (("toe", -TOE_LIMIT_DEG, TOE_LIMIT_DEG), ("camber",) + CAMBER_RANGE_DEG):
            vals = c[sec]["values_deg"]
            if c[sec]["command"] != "constant" and any(
                    not isinstance(x, (int, float)) or not lo <= x <= hi for x in vals):
                raise InputError("angle schedule out of the rig's range", source=source,
                                 key=f"{sec}.values_deg", value=vals, allowed=f"[{lo}, {hi}] deg")

        if c["toe"]["command"] == "chirp":
            v = c["rig"]["speed_m_per_s"]
            if v <= 0 or c["passes"]["distance_m"] / v < sum(CHIRP_DURATIONS_S[:2]):
                raise InputError("the chirp test needs the run to cover at least two frequency "
                                 "segments", source=source, key="passes.distance_m",
                                 value=c["passes"]["distance_m"],
                                 allowed=f">= {sum(CHIRP_DURATIONS_S[:2]) * v:.1f} m (whole test: "
                                         f"{sum(CHIRP_DURATIONS_S) * v:.1f} m)")

    def _pass_param(self, key: str, k: int) -> float:
        v = self.cfg["passes"][key]
        return float(v[k] if len(v) > 1 else v[0])

    def pass_duration(self) -> float:
        r = self.cfg["rig"]
        v = r["speed_m_per_s"]
        run = self.cfg["passes"]["distance_m"] / v if v > 0 else self.cfg["scenario"]["duration_s"]
        return r["settle_s"] + r["accel_s"] + run

    def _make_terrain(self) -> TerrainGrid:
        c = self.cfg
        r = self.radius_m
        n = c["passes"]["count"]
        pts = []
        v = c["rig"]["speed_m_per_s"]
        travel = 0.5 * v * c["rig"]["accel_s"] + c["passes"]["distance_m"]
        for k in range(n):
            x0, y0 = self._pass_param("start_x_m", k), self._pass_param("start_y_m", k)
            hd = math.radians(self._pass_param("heading_deg", k))
            pts += [(x0, y0), (x0 + travel * math.cos(hd), y0 + travel * math.sin(hd))]
        pts = np.array(pts)
        margin = 2 * r + 0.5
        half_w = 0.5 * c["terrain"]["width_m"]
        x_min = pts[:, 0].min() - margin
        x_max = pts[:, 0].max() + margin
        if c["terrain"]["length_m"] > 0:
            x_max = x_min + c["terrain"]["length_m"]
        crossing = np.ptp(pts[:, 1]) > 1e-9
        y_min = (pts[:, 1].min() - margin) if crossing else pts[:, 1].min() - half_w
        y_max = (pts[:, 1].max() + margin) if crossing else pts[:, 1].max() + half_w
        spec = GridSpec(x_min_m=x_min, y_min_m=y_min, length_x_m=x_max - x_min,
                        length_y_m=y_max - y_min, spacing_m=c["terrain"]["spacing_m"],
                        tile_nodes=c["terrain"]["tile_nodes"])
        if c["road"]:
            if self.soil is not None:
                raise InputError("a [road] is rigid ground", source=self.source,
                                 key="terrain.deformable", value=True, allowed="false with [road]")
            from hsstm_mj.terrain.roads import make_road

            return make_road(c["road"], source=self.source, spec=spec,
                             base_dir=Path(self.source).parent if Path(self.source).exists() else None)
        return TerrainGrid(spec, self.soil, deformable=self.soil is not None, initial_height=0.0)

    def resolved_extra(self) -> dict:
        soil = self.soil.resolved() if self.soil is not None else None
        s = self.terrain.spec
        return {"soil_parameters": soil,
                "terrain_grid": {"x_min_m": s.x_min_m, "y_min_m": s.y_min_m,
                                 "length_x_m": s.length_x_m, "length_y_m": s.length_y_m,
                                 "spacing_m": s.spacing_m, "nodes": s.nx * s.ny}}

    # ------------------------------------------------------------------ model
    def build_model(self, k: int) -> mujoco.MjModel:
        c = self.cfg
        spec = mujoco.MjSpec.from_file(str(MODELS_DIR / "single_wheel_rig" / "scene.xml"))
        spec.option.timestep = c["scenario"]["timestep_s"]
        r, w = self.radius_m, self.width_m
        g = spec.geom("wheel")
        g.size = [r, w / 2, 0]
        g.mass = c["wheel"]["mass_kg"]
        mark = spec.geom("wheel_mark")
        mark.size = [0.8 * r, w / 2 + 0.002, 0.02 * r]
        base = spec.body("rig_base")
        hd = math.radians(self._pass_param("heading_deg", k))
        base.pos = [self._pass_param("start_x_m", k), self._pass_param("start_y_m", k), 0.0]
        base.quat = [math.cos(hd / 2), 0, 0, math.sin(hd / 2)]
        # carriage height: the wheel's lowest point touches z = 0 at load_z = 0
        spec.body("carriage").pos = [0, 0, 0.6 + r]
        fork = spec.geom("fork")
        fork.pos = [0, w / 2 + 0.08, 0.05]
        hf = spec.hfield("terrain")
        ter = self.terrain.spec
        hf.size = [ter.length_x_m / 2, ter.length_y_m / 2, 0.6, 0.05]
        hf.nrow = min(401, max(11, int(ter.length_y_m / 0.02) + 1))
        hf.ncol = min(801, max(11, int(ter.length_x_m / 0.02) + 1))
        hf.userdata = [0.0] * (hf.nrow * hf.ncol)
        tg = spec.geom("terrain")
        tg.pos = [ter.x_min_m + ter.length_x_m / 2, ter.y_min_m + ter.length_y_m / 2, -0.5]
        return spec.compile()

    # ------------------------------------------------------------------ run
    def run(self, out_dir: Path) -> RunResult:
        results = [self._run_pass(k) for k in range(self.cfg["passes"]["count"])]
        channels, metrics = {}, {}
        n_pass = len(results)
        for k, res in enumerate(results):
            suffix = "" if n_pass == 1 else f"_pass{k + 1}"
            for name, ch in res.channels.items():
                channels[name + suffix] = ch
            for name, v in res.metrics.items():
                metrics[name + suffix] = v
        self._profiles(metrics, results, out_dir)
        self._crossings(metrics)
        if self.cfg["scenario"]["plots"]:
            self._write_plots(out_dir, results)
        arrays = {}
        for k, res in enumerate(results):
            if res.hsstm is None:
                continue
            suffix = "" if n_pass == 1 else f"_pass{k + 1}"
            arrays.update({name + suffix: v for name, v in res.hsstm.items()})
            if self.cfg["scenario"]["plots"]:
                plot_hsstm_outputs(out_dir, res.hsstm, f"{self.hsstm_params.name} on "
                                   f"{self.soil.name}, pass {k + 1}", suffix)
        if arrays:
            write_npz_deterministic(out_dir / "hsstm_tire.npz", arrays)
        metrics["tiles_allocated"] = float(self.terrain.n_tiles_allocated)
        metrics["terrain_bytes"] = float(self.terrain.nbytes_allocated)
        self.terrain.save_state(out_dir / "terrain_state.npz")
        extra = {"passes": [r.metrics for r in results]}
        return RunResult(metrics=metrics, channels=channels,
                         sim_time_s=sum(r.metrics["sim_time_s"] for r in results), extra=extra,
                         stepping_wall_s=sum(r.stepping_wall_s for r in results))

    def _slip_command(self, t: float, t_run: float, t_end: float) -> float:
        s = self.cfg["slip"]
        return schedule_value(s["command"], s["value"], s["values"], s["step_s"], t, t_run, t_end)

    def _angle_command(self, sec: str, t: float, t_run: float, t_end: float) -> float:
        a = self.cfg[sec]
        return math.radians(schedule_value(a["command"], a["angle_deg"], a["values_deg"],
                                           a["step_s"], t, t_run, t_end))

    def _run_pass(self, k: int) -> PassResult:
        c = self.cfg
        rut_before = self._centreline_rut(k)
        model = self.build_model(k)
        data = mujoco.MjData(model)
        ids = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
               for n in ("carriage_x", "load_z", "toe", "camber", "wheel_spin")}
        dof = {n: model.jnt_dofadr[j] for n, j in ids.items()}
        act = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
               for n in ("carriage_speed", "load_force", "toe_servo", "camber_servo",
                         "spindle_torque", "spindle_speed")}
        wheel_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wheel")
        load_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "load_frame")
        r_w = self.radius_m
        W = c["rig"]["load_n"]
        grav = -model.opt.gravity[2]
        m_vert = float(model.body_subtreemass[load_body])
        # wheel-speed servo gain: stiff against the soil torque scale W R per (V/R) of speed error
        v_set = c["rig"]["speed_m_per_s"]
        kv = c["slip"]["servo_gain_nms"] or 2000.0 * W * r_w / max(v_set / r_w, 0.1)
        control = c["slip"]["control"]
        model.dof_damping[dof["load_z"]] = c["rig"]["vertical_damping_n_s_per_m"]
        model.actuator_gainprm[act["spindle_speed"], 0] = kv if control == "speed_servo" else 0.0
        model.actuator_biasprm[act["spindle_speed"], 2] = -kv if control == "speed_servo" else 0.0
        tire = self.make_tire()
        coupling = TireCoupling(model, data, [("wheel", tire)], self.terrain)
        coupling.reset()
        self.model, self.data = model, data
        self.hfield_mirrors = [HFieldMirror(model, self.terrain, "terrain", "terrain")]
        dt = model.opt.timestep
        t_settle = c["rig"]["settle_s"]
        t_run = t_settle + c["rig"]["accel_s"]
        t_end = self.pass_duration()
        n_steps = int(round(t_end / dt))
        every = c["scenario"]["log_every"]
        n_log = n_steps // every + 1
        names = rig_control.CHANNELS        # the rows of rec (also the compiled loops')
        rec = np.zeros((len(names), n_log))
        col = {n: i for i, n in enumerate(names)}
        pid = {"i": 0.0, "e_prev": 0.0}
        load_i = {"i": 0.0}
        definition = c["slip"]["definition"]
        wr = W * r_w
        kp, ki, kd = (c["slip"]["pid_kp"] * wr, c["slip"]["pid_ki"] * c["slip"]["pid_kp"] * wr,
                      c["slip"]["pid_kd"] * c["slip"]["pid_kp"] * wr)
        state = {"step": 0, "k": 0}
        hd = math.radians(self._pass_param("heading_deg", k))
        u_travel = (math.cos(hd), math.sin(hd))       # carriage direction (world, horizontal)
        extra_rec: dict[str, np.ndarray] = {}  # the tire model's own extra channels

        # per-step constants of the controllers (the same values the config lookups give)
        accel_div = max(c["rig"]["accel_s"], 1e-9)
        load_active = c["rig"]["load_mode"] == "active"
        load_kp, load_ki = c["rig"]["load_kp"], c["rig"]["load_ki"]
        a_speed, a_load, a_toe, a_camber, a_torque, a_servo = (
            act["carriage_speed"], act["load_force"], act["toe_servo"], act["camber_servo"],
            act["spindle_torque"], act["spindle_speed"])
        q_x, q_spin = dof["carriage_x"], dof["wheel_spin"]
        toe_fixed, camber_fixed = (math.radians(c[sec]["angle_deg"])
                                   if c[sec]["command"] == "constant" else None
                                   for sec in ("toe", "camber"))
        slip_fixed = c["slip"]["value"] if c["slip"]["command"] == "constant" else None

        def controllers(m, d):
            t = d.time
            out = coupling.outputs[0]
            v_cmd = 0.0 if t < t_settle else v_set * min(1.0, (t - t_settle) / accel_div)
            ctrl = d.ctrl
            ctrl[a_speed] = v_cmd
            # normal load: feed-forward dead weight, plus PI on the measured wheel load when active
            u = -(W - m_vert * grav)
            if load_active:
                err = (W - out.force_world[2]) / W
                load_i["i"] += err * dt
                u -= W * (load_kp * err + load_ki * load_i["i"])
            ctrl[a_load] = u
            ctrl[a_toe] = (self._angle_command("toe", t, t_run, t_end) if toe_fixed is None
                           else toe_fixed)
            ctrl[a_camber] = (self._angle_command("camber", t, t_run, t_end) if camber_fixed is None
                              else camber_fixed)
            s_cmd = self._slip_command(t, t_run, t_end) if slip_fixed is None else slip_fixed
            qvel = d.qvel
            v = qvel[q_x]
            omega = qvel[q_spin]
            torque = 0.0
            if control == "speed_servo":
                if definition == "terra":
                    w_cmd = v / (r_w * (1.0 - s_cmd)) if s_cmd >= 0 else v * (1.0 + s_cmd) / r_w
                else:
                    w_cmd = v * (1.0 + s_cmd) / r_w
                ctrl[a_servo] = w_cmd
                torque = kv * (w_cmd - omega)
            elif control == "pid" and t >= t_settle:
                s_meas = out.slip_terra if definition == "terra" else out.slip_ratio
                e = s_cmd - s_meas
                if definition == "vd":
                    # kappa's denominator |V| vanishes at the start of the run: act on the slip
                    # velocity error (R w - V) - kappa* V instead, scaled to unit slip at the set
                    # speed (the same gains once at speed)
                    e *= max(abs(v), SLIP_SPEED_EPS) / max(v_set, SLIP_SPEED_EPS)
                pid["i"] += e * dt
                de = (e - pid["e_prev"]) / dt
                pid["e_prev"] = e
                torque = kp * e + ki * pid["i"] + kd * de
                ctrl[a_torque] = torque
            st = state
            if st["step"] % every == 0 and st["k"] < n_log:
                kk = st["k"]
                fw, mw = out.force_w, out.moment_w
                vals = (t, d.qpos[q_x], v, fw[0], fw[1], fw[2], mw[0], mw[1], mw[2],
                        torque, omega, out.slip_terra, out.slip_ratio, out.slip_angle_rad,
                        out.camber_rad, out.sinkage_m, out.patch_area_m2,
                        out.extra.get("patch_length", 0.0), out.extra.get("patch_width", 0.0),
                        s_cmd, W, out.extra.get("bulldozing_force", 0.0), d.xpos[wheel_body][2],
                        out.force_world[2], out.force_world[0] * u_travel[0]
                        + out.force_world[1] * u_travel[1],
                        out.force_world[1] * u_travel[0] - out.force_world[0] * u_travel[1])
                rec[:, kk] = vals
                for name, value in out.extra.items():
                    arr_e = extra_rec.get(name)
                    if arr_e is None:
                        arr_e = extra_rec[name] = np.full(n_log, np.nan)
                    arr_e[kk] = value
                st["k"] = kk + 1
            st["step"] += 1

        want_field = c["output"]["field_at_end"] and hasattr(tire, "record_field")
        monitor = None
        if self.hsstm_params is not None and self.soil is not None:
            frac = c["rig"]["steady_fraction"]
            monitor = HsstmPassMonitor(tire, t_end - frac * (t_end - t_run))
        n_python_steps = n_steps
        t_wall = time.perf_counter()
        if single_wheel_fast.eligible(self, tire):  # the same steps compiled, same numbers
            state["k"] = single_wheel_fast.run_steps(
                self, k, model, data, tire, n_steps=n_steps, dof=dof, act=act,
                wheel_body=wheel_body, every=every, n_log=n_log, rec=rec, extra_rec=extra_rec, W=W,
                m_vert=m_vert, grav=grav, kv=kv, kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set,
                t_settle=t_settle, t_run=t_run, t_end=t_end, want_field=want_field,
                u_travel=u_travel)
            n_python_steps = 0
        elif mf_rig_fast.eligible(self, tire):  # the same steps compiled, to round-off
            state["k"] = mf_rig_fast.run_steps(
                self, k, model, data, tire, n_steps=n_steps, dof=dof, act=act,
                wheel_body=wheel_body, every=every, n_log=n_log, rec=rec, extra_rec=extra_rec, W=W,
                m_vert=m_vert, grav=grav, kv=kv, kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set,
                t_settle=t_settle, t_run=t_run, t_end=t_end, u_travel=u_travel)
            n_python_steps = 0
        elif hsstm_rig_fast.eligible(self, tire):  # the same steps compiled, same numbers
            state["k"] = hsstm_rig_fast.run_steps(
                self, k, model, data, tire, monitor, n_steps=n_steps, dof=dof, act=act,
                wheel_body=wheel_body, every=every, n_log=n_log, rec=rec, extra_rec=extra_rec, W=W,
                m_vert=m_vert, grav=grav, kv=kv, kp=kp, ki=ki, kd=kd, r_w=r_w, v_set=v_set,
                t_settle=t_settle, t_run=t_run, t_end=t_end, u_travel=u_travel)
            n_python_steps = 0
        for step in range(n_python_steps):
            if want_field and step == n_steps - 1:
                tire.record_field = True
            coupling.step(controllers)
            if monitor is not None:
                monitor.update(data.time, data.qvel[dof["wheel_spin"]], dt)
            if not math.isfinite(data.qpos[dof["load_z"]]) or data.qpos[dof["load_z"]] < -1.1:
                raise SimulationBlowUp(
                    f"single_wheel_rig pass {k + 1}: wheel sank through the rig's travel at "
                    f"t = {data.time:.3f} s (sinkage {coupling.outputs[0].sinkage_m:.3f} m): the soil "
                    f"cannot carry {W:.0f} N on this wheel")
            if self.observers:
                self.notify(model, data)
        stepping_wall_s = time.perf_counter() - t_wall
        rec = rec[:, :state["k"]]
        ts = {n: rec[col[n]] for n in names}
        field = {}
        if c["output"]["field_at_end"] and getattr(tire, "last_field_count", 0) > 0:
            f = tire.contact_field()
            field = {"theta": tire.contact_angles(), "pressure": f.pressure, "shear": f.shear[:, 0],
                     "x": f.points[:, 0], "y": f.points[:, 1], "sinkage": f.sinkage}
        metrics = self._steady_metrics(ts, t_run, t_end)
        metrics["sim_time_s"] = n_steps * dt
        hsstm = None
        if monitor is not None:
            metrics.update(monitor.metrics())
            win = ts["time"] >= monitor.t_start
            pmax = extra_rec["pressure_max"][:state["k"]]
            metrics["contact_pressure_max_pa"] = float(np.mean(pmax[win]))
            hsstm, hfield = hsstm_end_outputs(tire, self.terrain, monitor)
            if c["output"]["field_at_end"]:
                field = hfield
        if c["toe"]["command"] == "chirp":
            metrics.update(self._relaxation_estimate(ts, t_run))
        self._lift_wheel()
        metrics["rut_depth_m"] = self._centreline_rut(k)
        metrics["rut_depth_before_m"] = rut_before
        # sinkage below the surface the pass found (the previous passes' rut), i.e. the new sinkage
        metrics["sinkage_increment_m"] = metrics["sinkage_m"] - rut_before
        metrics["static_sinkage_m"] = float(np.mean(ts["sinkage"][(ts["time"] > 0.8 * t_settle) &
                                                                  (ts["time"] <= t_settle)])) \
            if t_settle > 0 else float("nan")
        units = {"time": "s", "x": "m", "speed": "m/s", "Fx": "N", "Fy": "N", "Fz": "N",
                 "Mx": "N m", "My": "N m", "Mz": "N m", "torque": "N m", "omega": "rad/s",
                 "slip_terra": "-", "slip_ratio": "-", "slip_angle": "rad", "camber": "rad",
                 "sinkage": "m", "patch_area": "m^2", "patch_length": "m", "patch_width": "m",
                 "slip_command": "-", "load_command": "N", "bulldozing_force": "N", "wheel_z": "m",
                 "Fz_world": "N", "F_travel": "N", "F_across": "N"}
        frames = {n: "W-axis" for n in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")}
        frames.update({"x": "rig", "wheel_z": "world", "torque": "wheel spin axis",
                       "Fz_world": "world (vertical)",
                       "F_travel": "world, horizontal along the carriage's direction of travel",
                       "F_across": "world, horizontal, 90 deg left of the direction of travel"})
        channels = {n: Channel(ts[n], units[n], frames.get(n, "-")) for n in names}
        for name, values in extra_rec.items():
            if name not in channels:
                channels[f"tire.{name}"] = Channel(values[:state["k"]], "see the tire model's docs",
                                                   "-", "extra output of the tire model")
        return PassResult(metrics=metrics, channels=channels, field=field, hsstm=hsstm,
                          stepping_wall_s=stepping_wall_s)

    def _lift_wheel(self) -> None:
        """End of a pass: the wheel is lifted off, so the nodes it still loads spring back to their
        plastic rut (a tire model only releases the nodes it rolls off)."""
        if self.soil is None:
            return
        from hsstm_mj.analysis.maps import deformed_nodes

        x, y, p = deformed_nodes(self.terrain, "p")
        if x.size:
            self.terrain.apply_pressure(x, y, 0.0, b_m=self.width_m)

    def _relaxation_estimate(self, ts: dict, t_run: float) -> dict:
        """Relaxation length from the stepped-sine slip-angle test, dissertation (139)-(140)."""
        m = ts["time"] >= t_run
        est = estimate_relaxation_length(ts["time"][m] - t_run, ts["slip_angle"][m], ts["Fy"][m],
                                         self.cfg["rig"]["speed_m_per_s"])
        return {"relaxation_length_m": est.length, "relaxation_gain_n_per_rad": est.gain}

    def _steady_metrics(self, ts: dict, t_run: float, t_end: float) -> dict:
        frac = self.cfg["rig"]["steady_fraction"]
        t = ts["time"]
        win = t >= t_end - frac * (t_end - t_run)
        if win.sum() < 2:
            win = t >= t[-1] * 0.5

        def mean(n):
            return float(np.mean(ts[n][win]))

        W = self.cfg["rig"]["load_n"]
        # drawbar pull: the horizontal force the wheel delivers to the carriage along its travel
        dp, torque, v, om = mean("F_travel"), mean("torque"), mean("speed"), mean("omega")
        power_in = torque * om
        eff = dp * v / power_in if power_in > 1e-9 and dp > 0 else 0.0
        fz = mean("Fz")
        fz_world = mean("Fz_world")
        return {
            "drawbar_pull_n": dp,
            "drawbar_pull_coefficient": dp / W,
            "torque_nm": torque,
            "torque_coefficient": torque / (W * self.radius_m),
            "sinkage_m": mean("sinkage"),
            "tractive_efficiency": eff,
            "motion_resistance_n": -dp,
            "longitudinal_force_n": mean("Fx"),
            "lateral_force_n": mean("Fy"),
            "side_force_n": mean("F_across"),
            "aligning_moment_nm": mean("Mz"),
            "overturning_moment_nm": mean("Mx"),
            "normal_force_n": fz,
            "vertical_force_n": fz_world,
            "vertical_balance_error": (fz_world - W) / W,
            "load_error_max": float(np.max(np.abs(ts["Fz_world"][win] - W)) / W),
            "slip_terra": mean("slip_terra"),
            "slip_ratio": mean("slip_ratio"),
            "slip_angle_rad": mean("slip_angle"),
            "patch_area_m2": mean("patch_area"),
            "patch_length_m": mean("patch_length"),
            "patch_width_m": mean("patch_width"),
            "fz_std_n": float(np.std(ts["Fz"][win])),
            "sinkage_std_m": float(np.std(ts["sinkage"][win])),
        }

    # ------------------------------------------------------------------ outputs
    def _pass_line(self, k: int):
        """Start point, unit direction and the steady-run interval (distances along the line)."""
        v = self.cfg["rig"]["speed_m_per_s"]
        x0, y0 = self._pass_param("start_x_m", k), self._pass_param("start_y_m", k)
        hd = math.radians(self._pass_param("heading_deg", k))
        d0 = 0.5 * v * self.cfg["rig"]["accel_s"]
        return np.array([x0, y0]), np.array([math.cos(hd), math.sin(hd)]), \
            (d0, d0 + self.cfg["passes"]["distance_m"])

    def _centreline_rut(self, k: int) -> float:
        """Median rut depth along pass k's centreline over its constant-speed run [m]."""
        p0, u, (d0, d1) = self._pass_line(k)
        d = np.linspace(d0 + 0.1 * (d1 - d0), d1 - 0.1 * (d1 - d0), 200)
        pts = p0[None, :] + d[:, None] * u[None, :]
        xs, ys = pts[:, 0], pts[:, 1]
        i = np.rint((xs - self.terrain.spec.x_min_m) / self.terrain.spec.spacing_m).astype(int)
        j = np.rint((ys - self.terrain.spec.y_min_m) / self.terrain.spec.spacing_m).astype(int)
        return float(np.median(self.terrain.node_field("z0", i, j) - self.terrain.height(xs, ys)))

    def _crossings(self, metrics):
        """Rut depth where the centrelines of two non-parallel passes cross."""
        n = self.cfg["passes"]["count"]
        for a in range(n):
            for b in range(a + 1, n):
                pa, ua, ra = self._pass_line(a)
                pb, ub, rb = self._pass_line(b)
                det = ua[0] * (-ub[1]) - ua[1] * (-ub[0])
                if abs(det) < 1e-6:
                    continue
                rhs = pb - pa
                ta = (rhs[0] * (-ub[1]) - rhs[1] * (-ub[0])) / det
                tb = (ua[0] * rhs[1] - ua[1] * rhs[0]) / det
                if ra[0] <= ta <= ra[1] and rb[0] <= tb <= rb[1]:
                    x, y = pa + ta * ua
                    xs, ys, rut = self.terrain.sinkage_map(x - 0.05, x + 0.05, y - 0.05, y + 0.05)
                    metrics[f"crossing_depth_m_pass{a + 1}_pass{b + 1}"] = float(rut.max())

    def _profiles(self, metrics, results, out_dir):
        """Rut-depth map of the whole strip and cross-section profiles at the requested stations."""
        s = self.terrain.spec
        step = max(s.spacing_m, min(s.length_x_m, s.length_y_m) / 400)
        xs, ys, rut = self.terrain.sinkage_map(s.x_min_m, s.x_min_m + s.length_x_m, s.y_min_m,
                                               s.y_min_m + s.length_y_m, spacing_m=step)
        np.savez_compressed(out_dir / "rut_depth_map.npz", x=xs, y=ys, rut_depth=rut)
        metrics["rut_depth_max_m"] = float(rut.max())
        stations = self.cfg["passes"]["profile_x_m"]
        stations_y = self.cfg["passes"]["profile_y_m"]
        if not stations and not stations_y:
            p0, u, (d0, d1) = self._pass_line(0)
            mid = p0 + 0.5 * (d0 + d1) * u
            if abs(u[0]) >= abs(u[1]):
                stations = [round(float(mid[0]), 6)]
            else:
                stations_y = [round(float(mid[1]), 6)]
        yy = np.linspace(s.y_min_m, s.y_min_m + s.length_y_m, 400)
        xx = np.linspace(s.x_min_m, s.x_min_m + s.length_x_m, 400)
        profiles = {("x", x): (yy, self.terrain.height(np.full_like(yy, x), yy)) for x in stations}
        profiles.update({("y", y): (xx, self.terrain.height(xx, np.full_like(xx, y)))
                         for y in stations_y})
        for (ax_name, st), (_, hh) in profiles.items():
            metrics[f"profile_min_height_m_at_{ax_name}{st:g}"] = float(hh.min())
        if not self.cfg["scenario"]["plots"]:
            return
        fig, ax = plots.new_figure()
        im = ax.pcolormesh(xs, ys, rut.T * 100, shading="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label="rut depth [cm]")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("Rut depth after all passes (dashed: profile stations)")
        for ax_name, st in profiles:
            (ax.axvline if ax_name == "x" else ax.axhline)(st, color="tab:cyan", ls="--", lw=0.8)
        plots.save(fig, out_dir / "rut_depth_map.png")
        if profiles:
            fig, ax = plots.new_figure()
            lo, hi = np.inf, -np.inf
            for (ax_name, st), (cc, hh) in profiles.items():
                across = "y" if ax_name == "x" else "x"
                ax.plot(cc, hh * 100, label=f"{ax_name} = {st:g} m (along {across})")
                dug = cc[np.abs(hh) > 1e-4]
                if dug.size:
                    lo, hi = min(lo, dug.min()), max(hi, dug.max())
            if lo < hi:
                ax.set_xlim(lo - 0.3, hi + 0.3)
            ax.set_xlabel("position across the rut: y for x-stations, x for y-stations [m]")
            ax.set_ylabel("surface height [cm]")
            ax.set_title("Rut cross-sections")
            ax.legend()
            plots.save(fig, out_dir / "rut_profiles.png")

    def _write_plots(self, out_dir: Path, results: list[PassResult]) -> None:
        fig, axes = plots.new_figure(2, 2, figsize=(10, 7))
        for k, res in enumerate(results):
            ch = res.channels
            t = ch["time"].values
            lab = f"pass {k + 1}"
            axes[0, 0].plot(t, ch["Fx"].values, label=f"Fx {lab}")
            axes[0, 0].plot(t, ch["Fz"].values, "--", label=f"Fz {lab}")
            axes[0, 1].plot(t, ch["sinkage"].values * 100, label=lab)
            axes[1, 0].plot(t, ch["slip_terra"].values, label=f"measured {lab}")
            axes[1, 0].plot(t, ch["slip_command"].values, ":", label=f"command {lab}")
            axes[1, 1].plot(t, ch["torque"].values, label=lab)
        axes[0, 0].set_ylabel("force [N] (W-axis)")
        axes[0, 1].set_ylabel("sinkage [cm]")
        axes[1, 0].set_ylabel("slip i [-]")
        axes[1, 1].set_ylabel("spindle torque [N m]")
        for ax in axes.flat:
            ax.set_xlabel("time [s]")
            ax.legend(fontsize=8)
        ground = self.soil.name if self.soil is not None else "rigid ground"
        fig.suptitle(f"Single-wheel rig, {ground}, W = {self.cfg['rig']['load_n']:.0f} N")
        plots.save(fig, out_dir / "rig_time_histories.png")
        sweeping = self.cfg["slip"]["command"] != "constant" or self.cfg["toe"]["command"] != "constant"
        if sweeping:
            plot_force_slip_loops(out_dir / "force_slip_loops.png",
                                  [(f"pass {k + 1}", r.channels) for k, r in enumerate(results)])
        res = results[-1]
        if res.field:
            fig, ax = plots.new_figure()
            th = np.degrees(res.field["theta"])
            order = np.argsort(th)
            ax.plot(th[order], res.field["pressure"][order] / 1e3, ".", ms=2, label="normal stress")
            ax.plot(th[order], res.field["shear"][order] / 1e3, ".", ms=2, label="shear stress")
            ax.set_xlabel("contact angle [deg] (+ = front)")
            ax.set_ylabel("stress [kPa]")
            ax.set_title("Contact stresses at the end of the last pass")
            ax.legend()
            plots.save(fig, out_dir / "contact_stress.png")
