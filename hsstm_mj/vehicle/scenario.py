"""Full-vehicle handling scenarios (scenario kind ``vehicle``): an MJCF car on four tyres, driven by
the driver of :mod:`hsstm_mj.vehicle.driver_numba` (steering schedule, speed PI, brake event).

The vehicle starts at the driver's target speed in static equilibrium (suspension preloads from
the static corner loads, :func:`hsstm_mj.vehicle.model.build_vehicle`), with the tyres' relaxation
states at zero; the steering input starts at ``steering.start_s`` (leave about a second for the
tyre forces to build up). Tyres: the Magic Formula tyre of a ``.tir`` file on every wheel,
through the compiled four-wheel path (``tires.path = "compiled"``) or the general per-wheel
interface (``"interface"``); both give the same results to round-off. See ``docs/vehicle.md``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from hsstm_mj.analysis import plots
from hsstm_mj.errors import InputError
from hsstm_mj.paths import TIRES_DIR
from hsstm_mj.scenario import Channel, FreeTable, Param, RunResult, Scenario
from hsstm_mj.tread.magic_formula import MFParameters, effective_rolling_radius
from hsstm_mj.tread.magic_formula_numba import PARAM_NAMES
from hsstm_mj.tread.mf_tire import MagicFormulaTire
from hsstm_mj.vehicle import metrics as vm
from hsstm_mj.vehicle.driver import (DRIVE_SHARES, SPEED_MODES, driver_constants,
                                     steering_end_s)
from hsstm_mj.vehicle.driver_numba import STEER_KINDS
from hsstm_mj.vehicle.model import CORNERS, LEFT, build_vehicle, model_path
from hsstm_mj.vehicle.reference import vehicle_single_track
from hsstm_mj.vehicle.sim import TIRE_PATHS, VehicleSim, log_channel_names
from hsstm_mj.vehicle.tires import CompiledMFTires, FlatGround, MirroredTire

#: largest MuJoCo step of the vehicle: the wheel-spin / relaxation mode (about 30 Hz for the
#: reference tyre, omega_n = sqrt(K_xk R^2 / (sigma_kappa I))) needs omega_n dt well below 2
MAX_TIMESTEP_S = 0.002
#: the .tir scaling factors a scenario may set in [tire_scaling]
SCALING_FACTORS = tuple(n for n in PARAM_NAMES if n.startswith("L")
                        and n not in ("LONGVL", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS"))
STEER_LIMIT_DEG = 30.0


def tire_file(name: str, source: str) -> Path:
    """A ``.tir`` path, a file in ``data/tires`` or its stem; else an InputError listing them."""
    p = Path(name)
    for cand in (p, TIRES_DIR / name, TIRES_DIR / f"{name}.tir"):
        if cand.is_file() and cand.suffix == ".tir":
            return cand
    raise InputError("no such tire property file", source=source, key="tires.file", value=name,
                     allowed=", ".join(sorted(q.stem for q in TIRES_DIR.glob("*.tir"))))


class VehicleScenario(Scenario):
    """A four-wheel vehicle with Magic Formula tyres in a handling manoeuvre on flat rigid ground."""

    kind = "vehicle"
    SCHEMA = {
        "vehicle": {
            "model": Param("vehicle_sedan", doc="vehicle model directory under models/"),
        },
        "tires": {
            "file": Param("reference_tire_tvd3", doc=".tir file (data/tires stem or path) on all "
                                                     "four wheels; wheel size from it"),
            "path": Param("compiled", choices=TIRE_PATHS,
                          doc="compiled four-wheel kernel or the general per-wheel interface"),
            "right_side": Param("mirrored", choices=("mirrored", "as_file"),
                                doc="right-hand wheels: mirror image of the file's tyre, or as is"),
            "pressure_pa": Param(0.0, "Pa", lo=0.0, hi=1e6, doc="inflation pressure (0 = INFLPRES)"),
            "limits": Param("clip", choices=("clip", "off"),
                            doc="MF validity ranges and low-speed model: saturate, or off"),
            "relaxation": Param("tir", choices=("tir", "off"),
                                doc="relaxation lengths from the file, or steady state"),
        },
        "tire_scaling": FreeTable(doc="MF scaling factors (LMUX = 0.8, ...) applied to the file"),
        "driver": {
            "speed_m_per_s": Param(20.0, "m/s", lo=0.0, hi=70.0, lo_open=True,
                                   doc="initial and target speed"),
            "speed_mode": Param("hold", choices=SPEED_MODES,
                                doc="hold: PI on speed; coast: no torque from coast_start_s"),
            "coast_start_s": Param(0.0, "s", lo=0.0, hi=1e5),
            "speed_kp_per_s": Param(1.0, "1/s", lo=0.0, hi=100.0,
                                    doc="PI: acceleration command per m/s of speed error"),
            "speed_ki_per_s2": Param(0.5, "1/s^2", lo=0.0, hi=100.0),
            "accel_limit_m_per_s2": Param(5.0, "m/s^2", lo=0.0, hi=20.0, lo_open=True,
                                          doc="bound of the PI acceleration command"),
            "drive": Param("front", choices=tuple(DRIVE_SHARES), doc="driven axle(s)"),
            "pi_brakes": Param(True, doc="the speed controller may brake"),
        },
        "steering": {
            "input": Param("none", choices=STEER_KINDS),
            "amplitude_deg": Param(1.0, "deg", lo=-STEER_LIMIT_DEG, hi=STEER_LIMIT_DEG,
                                   doc="road-wheel angle (step value, sine amplitude, ramp limit)"),
            "start_s": Param(1.0, "s", lo=0.0, hi=1e5),
            "ramp_s": Param(0.1, "s", lo=0.0, hi=10.0, lo_open=True, doc="step rise time"),
            "frequency_hz": Param(0.5, "Hz", lo=0.0, hi=10.0, lo_open=True),
            "cycles": Param(1.0, "-", lo=0.0, hi=1000.0, lo_open=True),
            "dwell_s": Param(0.5, "s", lo=0.0, hi=10.0, doc="sine-with-dwell hold at -A"),
            "rate_deg_per_s": Param(1.0, "deg/s", lo=0.0, hi=100.0, lo_open=True,
                                    doc="ramp input rate (road wheel)"),
            "steering_ratio": Param(16.0, "-", lo=1.0, hi=40.0,
                                    doc="handwheel / road-wheel angle (handwheel channel only)"),
        },
        "brake": {
            "torque_nm": Param(0.0, "N m", lo=0.0, hi=2e4, doc="total brake torque of the event "
                                                               "(0 = no event)"),
            "start_s": Param(1.0, "s", lo=0.0, hi=1e5),
            "duration_s": Param(2.0, "s", lo=0.0, hi=1e5, lo_open=True),
            "ramp_s": Param(0.2, "s", lo=0.0, hi=10.0),
            "front_share": Param(0.7, "-", lo=0.0, hi=1.0),
        },
        "output": {
            "steady_window_s": Param(1.0, "s", lo=0.0, hi=1e4, lo_open=True,
                                     doc="window at the end of the run for steady-state metrics"),
        },
    }

    def __init__(self, cfg: dict, source: str):
        super().__init__(cfg, source)
        sc, st, tc = cfg["scenario"], cfg["steering"], cfg["tires"]
        if sc["timestep_s"] > MAX_TIMESTEP_S:
            raise InputError("time step too large for the tyre and wheel-spin dynamics",
                             source=source, key="scenario.timestep_s", value=sc["timestep_s"],
                             allowed=f"<= {MAX_TIMESTEP_S} s")
        model_path(cfg["vehicle"]["model"], source)
        scaling = cfg["tire_scaling"]
        for key, value in scaling.items():
            if key not in SCALING_FACTORS:
                raise InputError("unknown MF scaling factor", source=source,
                                 key=f"tire_scaling.{key}", value=key,
                                 allowed=", ".join(SCALING_FACTORS))
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise InputError("a scaling factor is a number >= 0", source=source,
                                 key=f"tire_scaling.{key}", value=value, allowed="[0, inf)")
        params = MFParameters.from_tir(tire_file(tc["file"], source))
        self.params = params.replace(**scaling) if scaling else params
        if st["input"] != "none" and st["start_s"] >= sc["duration_s"]:
            raise InputError("the steering input starts after the end of the run", source=source,
                             key="steering.start_s", value=st["start_s"],
                             allowed=f"< scenario.duration_s = {sc['duration_s']} s")
        if cfg["brake"]["torque_nm"] > 0 and cfg["brake"]["start_s"] >= sc["duration_s"]:
            raise InputError("the brake event starts after the end of the run", source=source,
                             key="brake.start_s", value=cfg["brake"]["start_s"],
                             allowed=f"< scenario.duration_s = {sc['duration_s']} s")
        self.tires = [self.make_tire() for _ in CORNERS]
        self.vehicle = None
        self.sim = None

    def make_tire(self) -> MagicFormulaTire:
        tc = self.cfg["tires"]
        return MagicFormulaTire(self.params, pressure=tc["pressure_pa"] or None,
                                limits=tc["limits"], relaxation=tc["relaxation"])

    def mirrored(self) -> list[bool]:
        mirror = self.cfg["tires"]["right_side"] == "mirrored"
        return [mirror and not left for left in LEFT]

    def build(self) -> VehicleSim:
        """Compile the vehicle and its tyres; the returned simulation is at the initial state."""
        c = self.cfg
        dt = c["scenario"]["timestep_s"]
        v0 = c["driver"]["speed_m_per_s"]
        veh = build_vehicle(c["vehicle"]["model"], self.tires, speed_m_per_s=v0, timestep_s=dt,
                            source=self.source)
        loads = veh.static.corner_load_n
        re = float(np.mean([effective_rolling_radius(t.params, f, 0.0, t.pressure)
                            for t, f in zip(self.tires, loads)]))
        drv = driver_constants(c, mass_kg=veh.static.mass_kg, rolling_radius_m=re,
                               steer_limit_rad=veh.steer_limit_rad,
                               suspension_q0=veh.static.suspension_q_m, source=self.source)
        n_steps = int(round(c["scenario"]["duration_s"] / dt))
        mirrored = self.mirrored()
        if c["tires"]["path"] == "compiled":
            tires = CompiledMFTires(self.tires, mirrored, veh.wheels, veh.chassis)
            sim = VehicleSim(veh, drv, tire_path="compiled", compiled_tires=tires,
                             n_steps=n_steps, log_every=c["scenario"]["log_every"])
        else:
            models = [(f"wheel_{k}", MirroredTire(self.make_tire()) if m else self.make_tire())
                      for k, m in zip(CORNERS, mirrored)]
            sim = VehicleSim(veh, drv, tire_path="interface", wheel_models=models,
                             terrain=FlatGround(0.0), n_steps=n_steps,
                             log_every=c["scenario"]["log_every"])
        self.vehicle, self.sim = veh, sim
        self.model, self.data = veh.model, veh.data
        return sim

    def resolved_extra(self) -> dict:
        if self.vehicle is None:
            self.build()
        s = self.vehicle.static
        return {"vehicle_static": {
            "mass_kg": s.mass_kg, "weight_n": s.weight_n, "cg_chassis_frame_m": s.cg,
            "wheelbase_m": s.wheelbase_m, "lf_m": s.lf_m, "lr_m": s.lr_m,
            "track_front_m": s.track_front_m, "track_rear_m": s.track_rear_m,
            "corner_load_n": dict(zip(CORNERS, s.corner_load_n)),
            "static_tyre_deflection_m": dict(zip(CORNERS, s.deflection_m)),
            "tire_source": self.params.source}}

    # ------------------------------------------------------------------ video / viewer hooks
    def overlay_forces(self, model, data) -> list[tuple[np.ndarray, np.ndarray]]:
        """Force arrows of the video overlay: each tyre's force (``xfrc_applied`` of its wheel body,
        world frame) at the wheel's COM. The chassis, which the camera follows, carries none."""
        return [(data.xipos[b].copy(), data.xfrc_applied[b, :3].copy()) for b in self.vehicle.wheels]

    def readout(self, model, data) -> dict[str, str]:
        """Readout rows: the vertical and lateral tyre forces of the four corners [N]."""
        f = data.xfrc_applied[self.vehicle.wheels, :3]
        return {f"F_z {' '.join(CORNERS)}": " ".join(f"{v:.0f}" for v in f[:, 2]) + " N",
                f"F_y {' '.join(CORNERS)}": " ".join(f"{v:.0f}" for v in f[:, 1]) + " N"}

    # ------------------------------------------------------------------ run
    def run(self, out_dir: Path) -> RunResult:
        sim = self.build()
        if self.observers:
            sim.observers.append(lambda m, d: self.notify(m, d))
        t_wall = time.perf_counter()
        sim.run()
        stepping_wall_s = time.perf_counter() - t_wall
        raw = sim.channels()
        raw["handwheel_angle"] = raw["steer_command"] * self.cfg["steering"]["steering_ratio"]
        units = {n: (u, f) for n, u, f in log_channel_names()}
        units["handwheel_angle"] = ("rad", "handwheel")
        channels = {n: Channel(v, units[n][0], units[n][1]) for n, v in raw.items()}
        metrics = self.metrics(raw)
        metrics["sim_time_s"] = sim.step_index * self.model.opt.timestep
        if self.cfg["scenario"]["plots"]:
            self.write_plots(out_dir, raw)
        return RunResult(metrics=metrics, channels=channels, sim_time_s=metrics["sim_time_s"],
                         stepping_wall_s=stepping_wall_s)

    def metrics(self, ch: dict) -> dict[str, float]:
        c = self.cfg
        st = self.vehicle.static
        out = vm.common_metrics(ch, st.weight_n)
        steer = c["steering"]
        kind = steer["input"]
        t0, t1 = steer["start_s"], steering_end_s(steer)
        if kind == "step":
            out.update(vm.step_steer_metrics(ch, t0, t1, st.wheelbase_m,
                                             c["output"]["steady_window_s"]))
            self._reference(out, math.radians(out["steady_road_wheel_angle_deg"]),
                            out["steady_speed_m_per_s"])
        elif kind == "sine":
            out.update(vm.sine_metrics(ch, t0, t1, steer["frequency_hz"]))
        elif kind == "sine_dwell":
            out.update(vm.sine_dwell_metrics(ch, t0, steer["frequency_hz"], steer["dwell_s"],
                                             math.copysign(1.0, steer["amplitude_deg"])))
        elif kind == "ramp":
            out.update(vm.ramp_metrics(ch, t0, st.wheelbase_m))
        if c["brake"]["torque_nm"] > 0:
            b = c["brake"]
            out.update(vm.longitudinal_metrics(ch, b["start_s"], b["start_s"] + b["duration_s"]))
        elif c["driver"]["speed_mode"] == "coast":
            out.update(vm.longitudinal_metrics(ch, c["driver"]["coast_start_s"],
                                               c["scenario"]["duration_s"]))
        return out

    def _reference(self, out: dict, delta: float, speed: float) -> None:
        """Linear single-track references at the measured road-wheel angle and speed."""
        if delta == 0.0:
            return
        tire = self.tires[0]
        for model in ("extended", "bicycle"):
            ref = vehicle_single_track(self.vehicle, tire, delta, speed, model)
            out[f"linear_{model}_yaw_rate_gain_1_per_s"] = ref.yaw_rate_gain
            out[f"linear_{model}_understeer_gradient_deg_per_g"] = (
                ref.understeer_gradient * vm.RAD_PER_MS2_TO_DEG_PER_G)

    # ------------------------------------------------------------------ plots
    def write_plots(self, out_dir: Path, ch: dict) -> None:
        t = ch["time"]
        fig, axes = plots.new_figure(3, 2, figsize=(11, 8.5))
        deg = np.degrees
        axes[0, 0].plot(t, deg(ch["steer_command"]), label="command")
        axes[0, 0].plot(t, deg(0.5 * (ch["steer_fl"] + ch["steer_fr"])), "--", label="measured")
        axes[0, 0].set_ylabel("road-wheel angle [deg]")
        axes[0, 0].legend(fontsize=8)
        axes[0, 1].plot(t, deg(ch["yaw_rate"]))
        axes[0, 1].set_ylabel("yaw rate [deg/s]")
        axes[1, 0].plot(t, ch["a_y"])
        axes[1, 0].set_ylabel("lateral acceleration [m/s^2]")
        axes[1, 1].plot(t, deg(ch["sideslip"]))
        axes[1, 1].set_ylabel("sideslip [deg]")
        axes[2, 0].plot(t, deg(ch["roll"]))
        axes[2, 0].set_ylabel("roll [deg]")
        axes[2, 1].plot(t, ch["speed"])
        axes[2, 1].set_ylabel("speed V_x [m/s]")
        for ax in axes.flat:
            ax.set_xlabel("time [s]")
        fig.suptitle(f"{self.cfg['scenario']['name']}: vehicle response")
        plots.save(fig, out_dir / "vehicle_time_histories.png")

        fig, axes = plots.new_figure(4, 1, figsize=(9, 10), sharex=True)
        for c in CORNERS:
            axes[0].plot(t, ch[f"Fz_{c}"], label=c)
            axes[1].plot(t, ch[f"Fy_{c}"], label=c)
            axes[2].plot(t, ch[f"Fx_{c}"], label=c)
            axes[3].plot(t, deg(ch[f"slip_angle_{c}"]), label=c)
        for ax, lab in zip(axes, ("F_z [N]", "F_y [N] (W-axis)", "F_x [N] (W-axis)",
                                  "slip angle [deg] (ISO-W)")):
            ax.set_ylabel(lab)
        axes[0].legend(fontsize=8, ncol=4)
        axes[3].set_xlabel("time [s]")
        fig.suptitle("Tyre forces per wheel")
        plots.save(fig, out_dir / "wheel_forces.png")

        fig, ax = plots.new_figure()
        ax.plot(ch["x"], ch["y"])
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("Trajectory of the chassis reference point")
        plots.save(fig, out_dir / "trajectory.png")
