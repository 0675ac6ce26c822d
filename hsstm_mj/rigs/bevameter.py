"""Bevameter (plate loading / unloading) rig — dissertation 5.9.2, Figures 32-33; SPEC section 6.

A rigid plate on a vertical slide is driven by a position servo to the sinkage command

``s(t) = (a0 + g t) (1 - cos(2 pi f t)) / 2``,

a sinusoid whose amplitude grows linearly with time, so each cycle unloads to the surface and then
reloads deeper than before. The plate's vertical force comes from the terrain grid
(:func:`hsstm_mj.terrain.grid_numba.load_flat_punch`, per-node multi-pass history, SPEC (157)/(158))
through ``xfrc_applied``; the servo reacts it.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import mujoco
import numpy as np

from hsstm_mj.analysis import plots
from hsstm_mj.coupling.hook import split_step
from hsstm_mj.errors import InputError, SimulationBlowUp
from hsstm_mj.paths import MODELS_DIR
from hsstm_mj.scenario import Channel, Param, RunResult, Scenario
from hsstm_mj.soil.params import load_soil
from hsstm_mj.soil import laws_numba as soil_laws
from hsstm_mj.terrain.grid import GridSpec, TerrainGrid
from hsstm_mj.terrain.grid_numba import load_flat_punch, node_slot
from hsstm_mj.terrain.hfield import HFieldMirror

SHAPES = ("circle", "rectangle")


def plate_geometry(shape: str, radius_m: float, length_m: float, width_m: float) -> dict:
    """Area, perimeter and the law geometry of a plate (SPEC section 1).

    Circle of radius R: ``b = R`` (Bekker's convention for circular plates), ``r_eq = R``,
    ``D_h = 2R``. Rectangle: ``b`` = the smaller side, ``r_eq = sqrt(A/pi)``, ``D_h = 4A/L``.
    """
    if shape == "circle":
        area = math.pi * radius_m ** 2
        perimeter = 2 * math.pi * radius_m
        b, r_eq = radius_m, radius_m
    else:
        area = length_m * width_m
        perimeter = 2 * (length_m + width_m)
        b, r_eq = min(length_m, width_m), math.sqrt(area / math.pi)
    return {"area_m2": area, "perimeter_m": perimeter, "b_m": b, "r_eq_m": r_eq,
            "d_h_m": 4 * area / perimeter}


class BevameterScenario(Scenario):
    """Plate-sinkage test with a growing-amplitude sinusoidal sinkage command."""

    kind = "bevameter"
    SCHEMA = {
        "soil": {
            "name": Param("loose_sand_t10", doc="soil parameter set (data/soils)"),
        },
        "plate": {
            "shape": Param("circle", choices=SHAPES),
            "radius_m": Param(0.1, "m", lo=0.01, hi=0.5),
            "length_m": Param(0.2, "m", lo=0.01, hi=1.0),
            "width_m": Param(0.1, "m", lo=0.01, hi=1.0),
            "mass_kg": Param(10.0, "kg", lo=0.1, hi=1000.0),
        },
        "motion": {
            "frequency_hz": Param(1.0, "Hz", lo=0.01, hi=20.0),
            "amplitude_start_m": Param(0.0, "m", lo=0.0, hi=0.5),
            "amplitude_growth_m_per_s": Param(0.02, "m/s", lo=0.0, hi=1.0),
            "servo_kp_n_per_m": Param(2.0e6, "N/m", lo=1e3, hi=1e9),
        },
        "terrain": {
            "spacing_m": Param(0.01, "m", lo=1e-4, hi=0.1),
            "half_size_m": Param(0.4, "m", lo=0.05, hi=10.0),
        },
    }

    def __init__(self, cfg: dict, source: str):
        super().__init__(cfg, source)
        self.soil = load_soil(cfg["soil"]["name"])
        pl = cfg["plate"]
        self.geom = plate_geometry(pl["shape"], pl["radius_m"], pl["length_m"], pl["width_m"])
        half = cfg["terrain"]["half_size_m"]
        extent = pl["radius_m"] if pl["shape"] == "circle" else 0.5 * math.hypot(pl["length_m"],
                                                                                 pl["width_m"])
        if extent >= half:
            raise InputError("plate larger than the terrain window", source=source,
                             key="terrain.half_size_m", value=half, allowed=f"> {extent:g} m")
        spec = GridSpec(x_min_m=-half, y_min_m=-half, length_x_m=2 * half, length_y_m=2 * half,
                        spacing_m=cfg["terrain"]["spacing_m"])
        self.terrain = TerrainGrid(spec, self.soil, deformable=True, initial_height=0.0)
        self.terrain.ensure_region(-extent, extent, -extent, extent)

    def resolved_extra(self) -> dict:
        return {"soil_parameters": self.soil.resolved(), "plate_geometry": self.geom}

    def build_model(self) -> mujoco.MjModel:
        """Compile ``models/bevameter/scene.xml`` with the scenario's plate and terrain window."""
        spec = mujoco.MjSpec.from_file(str(MODELS_DIR / "bevameter" / "scene.xml"))
        pl = self.cfg["plate"]
        g = spec.geom("plate")
        if pl["shape"] == "circle":
            g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            g.size = [pl["radius_m"], 0.01, 0]
        else:
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [pl["length_m"] / 2, pl["width_m"] / 2, 0.01]
        g.mass = pl["mass_kg"]
        half = self.cfg["terrain"]["half_size_m"]
        hf = spec.hfield("terrain")
        hf.size = [half, half, 0.5, 0.05]
        spec.option.timestep = self.cfg["scenario"]["timestep_s"]
        act = spec.actuator("plate_servo")
        kp = self.cfg["motion"]["servo_kp_n_per_m"]
        total_mass = pl["mass_kg"] + 2.0
        act.gainprm[0] = kp
        act.biasprm[1] = -kp
        act.biasprm[2] = -2.0 * math.sqrt(kp * total_mass)  # critically damped servo
        return spec.compile()

    def sinkage_command(self, t: float) -> float:
        mo = self.cfg["motion"]
        amp = mo["amplitude_start_m"] + mo["amplitude_growth_m_per_s"] * t
        return amp * 0.5 * (1.0 - math.cos(2 * math.pi * mo["frequency_hz"] * t))

    def run(self, out_dir: Path) -> RunResult:
        model = self.build_model()
        data = mujoco.MjData(model)
        plate = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "plate")
        dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "plate_z")]
        mujoco.mj_forward(model, data)
        dt = model.opt.timestep
        n_steps = int(round(self.cfg["scenario"]["duration_s"] / dt))
        every = self.cfg["scenario"]["log_every"]
        n_log = n_steps // every
        pl = self.cfg["plate"]
        shape_code = 0 if pl["shape"] == "circle" else 1
        hx = pl["radius_m"] if shape_code == 0 else pl["length_m"] / 2
        hy = pl["radius_m"] if shape_code == 0 else pl["width_m"] / 2
        gm = self.geom
        soil_vec = self.terrain.soil_vector
        arr = self.terrain.arrays()
        z_surface = 0.0
        # the node under the plate centre, read directly from the pools in the step loop
        centre = node_slot(arr.directory, self.terrain.spec.tile_nodes, self.terrain.spec.nx // 2,
                           self.terrain.spec.ny // 2)
        rec = {k: np.zeros(n_log) for k in ("time", "plate_z", "command_sinkage", "sinkage", "force_z",
                                            "pressure", "loaded_area", "z_u", "p_u",
                                            "plastic_sinkage", "elastic_sinkage",
                                            "plate_speed_down")}
        log = {"k": 0, "step": 0}

        def forces(m, d):
            z_bottom = d.xpos[plate][2]
            v_down = -d.qvel[dof]
            f, area, _ = load_flat_punch(arr, soil_vec, 0.0, 0.0, shape_code, hx, hy, 0.0, z_bottom,
                                         v_down, gm["b_m"], gm["r_eq_m"], gm["d_h_m"])
            if not math.isfinite(f):
                raise SimulationBlowUp(f"bevameter: non-finite plate force at t = {d.time:.4f} s "
                                       f"(plate bottom z = {z_bottom:.4f} m)")
            self.terrain.version += 1
            d.xfrc_applied[plate, 2] = f
            d.ctrl[0] = z_surface - self.sinkage_command(d.time + dt)
            k = log["k"]
            if log["step"] % every == 0 and k < n_log:
                zu = float(arr.zu[centre])
                pu = float(arr.pu[centre])
                z_plastic = float(soil_laws.plastic_sinkage(soil_vec, zu, pu))
                sink = z_surface - z_bottom
                rec["time"][k] = d.time
                rec["plate_z"][k] = z_bottom
                rec["plate_speed_down"][k] = v_down
                rec["command_sinkage"][k] = self.sinkage_command(d.time)
                rec["sinkage"][k] = sink
                rec["force_z"][k] = f
                rec["pressure"][k] = f / gm["area_m2"]
                rec["loaded_area"][k] = area
                rec["z_u"][k] = zu
                rec["p_u"][k] = pu
                rec["plastic_sinkage"][k] = z_plastic
                rec["elastic_sinkage"][k] = max(0.0, sink - z_plastic) if f > 0 else 0.0
                log["k"] = k + 1
            log["step"] += 1

        self.model, self.data = model, data
        self.hfield_mirrors = [HFieldMirror(model, self.terrain, "terrain", "terrain")]
        t_wall = time.perf_counter()
        for _ in range(n_steps):
            split_step(model, data, forces)
            if self.observers:
                self.notify(model, data)
            if not np.all(np.isfinite(data.qpos)):
                raise SimulationBlowUp(f"bevameter: non-finite plate position at t = {data.time:.4f} s")
        stepping_wall_s = time.perf_counter() - t_wall
        if self.cfg["scenario"]["plots"]:
            self._write_plots(out_dir, rec)
        mirror_window = self.terrain.sinkage_map(-hx * 1.5, hx * 1.5, -hy * 1.5, hy * 1.5)
        np.save(out_dir / "rut_depth_map.npy", mirror_window[2])
        units = {"time": "s", "plate_z": "m", "command_sinkage": "m", "sinkage": "m", "force_z": "N",
                 "pressure": "Pa", "loaded_area": "m^2", "z_u": "m", "p_u": "Pa",
                 "plastic_sinkage": "m", "elastic_sinkage": "m",
                 "plate_speed_down": "m/s"}
        docs = {"sinkage": "plate sinkage below the initial surface when force_z was evaluated",
                "pressure": "force_z / nominal plate area",
                "plastic_sinkage": "rut depth z_u - p_u/k_u under the plate centre, SPEC (157)"}
        channels = {name: Channel(v, units[name], "world" if name in ("plate_z", "force_z") else "-",
                                  docs.get(name, "")) for name, v in rec.items()}
        metrics = {
            "max_sinkage_m": float(rec["sinkage"].max()),
            "max_pressure_pa": float(rec["pressure"].max()),
            "final_plastic_sinkage_m": float(rec["plastic_sinkage"][-1]),
            "final_z_u_m": float(rec["z_u"][-1]),
            "n_cycles": float(self.cfg["motion"]["frequency_hz"] * self.cfg["scenario"]["duration_s"]),
            "plate_area_m2": gm["area_m2"],
            "tiles_allocated": float(self.terrain.n_tiles_allocated),
        }
        return RunResult(metrics=metrics, channels=channels, sim_time_s=n_steps * dt,
                         stepping_wall_s=stepping_wall_s)

    def _write_plots(self, out_dir: Path, rec: dict) -> None:
        gm = self.geom
        soil_vec = self.terrain.soil_vector
        z = rec["sinkage"]
        p = rec["pressure"]
        fig, ax = plots.new_figure()
        ax.plot(z * 100, p / 1e3, lw=1.2, label="plate (terrain grid, incl. damping $C_{ng} v$)")
        zz = np.linspace(0, max(z.max(), 1e-4), 300)
        pv = np.array([soil_laws.virgin_pressure(soil_vec, zi, gm["b_m"], gm["r_eq_m"], gm["d_h_m"],
                                                 0.0)[0] for zi in zz])
        ax.plot(zz * 100, pv / 1e3, "k--", lw=0.8, label="virgin law, intact branch")
        ax.set_xlabel("sinkage z [cm]")
        ax.set_ylabel("pressure p [kPa]")
        ax.set_title(f"Pressure-sinkage, {self.soil.name}")
        ax.set_ylim(bottom=0, top=max(p.max(), 1.0) / 1e3 * 1.15)
        ax.legend()
        plots.save(fig, out_dir / "pressure_sinkage.png")

        fig, ax = plots.new_figure()
        t = rec["time"]
        ax.plot(t, rec["sinkage"] * 100, label="total sinkage")
        ax.plot(t, rec["plastic_sinkage"] * 100, label="plastic sinkage (rut)")
        ax.plot(t, rec["elastic_sinkage"] * 100, label="elastic sinkage")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("sinkage [cm]")
        ax.set_title("Plastic and elastic sinkage")
        ax.legend()
        plots.save(fig, out_dir / "sinkage_history.png")

        fig, ax = plots.new_figure()
        ax.plot(t, rec["plate_z"] * 100, label="plate lower face")
        ax.plot(t, -rec["command_sinkage"] * 100, "--", lw=0.8, label="command")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("height [cm]")
        ax.set_title("Plate height")
        ax.legend()
        plots.save(fig, out_dir / "plate_height.png")
