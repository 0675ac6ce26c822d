"""A series of single-wheel rig runs, each on fresh soil: every combination of
``series.soils x loads_n x pressures_pa x slip_angles_deg x slips``, each repeated ``repeats``
times with small seeded load and slip noise, with the standard terramechanics plots (drawbar pull,
torque, sinkage and tractive efficiency against slip), lateral-force plots against slip angle, the
F_x-F_y envelope of combined slip, contact-patch quantities against inflation pressure and, on
request, the steady-state Wong-Reece solver beside each straight-running case.

Every case is an independent single-pass run of :class:`~hsstm_mj.rigs.single_wheel.
SingleWheelRigScenario`; for thousands of cases across processes or machines use ``hsstm batch``.

``summary.json`` keeps one row per case in ``series`` (docs/single_wheel_rig.md, "Series"): the case
index ``case``, its levels (``soil``, ``load_n``, ``pressure_pa``, ``slip_angle_deg``, ``slip``,
``repeat``), what was actually commanded (``load_applied_n``, ``slip_command``), the steady W-axis
forces and moments under channel names (``Fx_n``, ``Fy_n``, ``Fz_n``, ``Mz_nm``) and every steady
metric of the pass (``drawbar_pull_n``, ``slip_terra``, ``slip_ratio``, ``sinkage_m``, ...).
"""
from __future__ import annotations

import copy
import itertools
import math
from pathlib import Path

import numpy as np

from hsstm_mj.analysis import plots
from hsstm_mj.errors import InputError
from hsstm_mj.rigs.single_wheel import (SLIP_LIMIT, TOE_LIMIT_DEG, SingleWheelRigScenario,
                                        plot_force_slip_loops)
from hsstm_mj.run import write_npz_deterministic
from hsstm_mj.scenario import Param, RunResult, Scenario
from hsstm_mj.soil import wong_reece
from hsstm_mj.soil.params import load_soil
from hsstm_mj.wheel.rigid import RigidWheelParams

SERIES_METRICS = ("drawbar_pull_coefficient", "torque_coefficient", "sinkage_m",
                  "tractive_efficiency", "drawbar_pull_n", "torque_nm")
#: further steady metrics kept per case in ``metrics`` (keys ``<tag>.<metric>``)
CASE_METRICS = SERIES_METRICS + ("vertical_balance_error", "slip_terra", "slip_ratio",
                                 "longitudinal_force_n", "lateral_force_n", "aligning_moment_nm",
                                 "patch_area_m2", "patch_length_m")
#: steady W-axis means repeated in each row under the channel names of ``timeseries.npz``
CHANNEL_ALIASES = {"Fx_n": "longitudinal_force_n", "Fy_n": "lateral_force_n",
                   "Fz_n": "normal_force_n", "Mz_nm": "aligning_moment_nm"}
LOAD_NOISE_MAX = 0.2
SLIP_NOISE_MAX = 0.05


class SingleWheelSeriesScenario(Scenario):
    """Rig runs over every combination of the ``[series]`` lists (module docstring)."""

    kind = "single_wheel_series"
    SCHEMA = {
        **copy.deepcopy(SingleWheelRigScenario.SCHEMA),
        "series": {
            "soils": Param(["medium_sandy_loam_t18"], doc="soil names ([] = the [soil] section's)"),
            "loads_n": Param([4000.0], "N", doc="nominal wheel loads"),
            "slips": Param([0.05, 0.1, 0.2, 0.3], "-",
                           doc="slip levels held constant by the [slip] controller in its "
                               "definition ([] = the [slip] command as given)"),
            "slip_angles_deg": Param([], "deg", doc="slip angles alpha (ISO-W; the rig's toe is "
                                                    "-alpha) ([] = the [toe] command as given)"),
            "pressures_pa": Param([], "Pa", doc="HSSTM inflation pressures ([] = the tire file's)"),
            "repeats": Param(1, lo=1, hi=50, doc="runs per combination"),
            "load_noise_rel": Param(0.0, "-", lo=0.0, hi=LOAD_NOISE_MAX,
                                    doc="standard deviation of the applied load per run, relative "
                                        "to the nominal load (normal, seeded by scenario.seed)"),
            "slip_noise": Param(0.0, "-", lo=0.0, hi=SLIP_NOISE_MAX,
                                doc="standard deviation of the commanded slip per run (absolute, "
                                    "normal, seeded by scenario.seed)"),
            "steady_state_solver": Param(True, doc="solve Wong-Reece for every straight-running "
                                                   "case on soil alongside (rigid wheel; for the "
                                                   "HSSTM a rigid wheel of the tire's radius and "
                                                   "tread width)"),
            "solver_theta_m": Param("bekker", choices=("bekker", "wong_reece"),
                                    doc="bekker: stress peak at the bottom and unloading-line rear "
                                        "(the dynamic model's assumptions); wong_reece: "
                                        "theta_m = (0.43 + 0.32 i) theta_1 and mirrored rear"),
        },
    }

    def __init__(self, cfg: dict, source: str):
        super().__init__(cfg, source)
        se = cfg["series"]
        if not se["loads_n"]:
            raise InputError("empty list", source=source, key="series.loads_n")
        self._check_numbers(se["slips"], "slips", lambda s: abs(s) <= SLIP_LIMIT,
                            f"[-{SLIP_LIMIT}, {SLIP_LIMIT}]")
        self._check_numbers(se["loads_n"], "loads_n", lambda w: w > 0, "> 0 N")
        self._check_numbers(se["slip_angles_deg"], "slip_angles_deg",
                            lambda a: abs(a) <= TOE_LIMIT_DEG, f"[-{TOE_LIMIT_DEG}, "
                                                               f"{TOE_LIMIT_DEG}] deg")
        self._check_numbers(se["pressures_pa"], "pressures_pa", lambda p: 1e4 <= p <= 1e6,
                            "[1e4, 1e6] Pa")
        if se["pressures_pa"] and cfg["wheel"]["model"] != "hsstm":
            raise InputError("inflation pressures are an HSSTM tire option", source=source,
                             key="series.pressures_pa", value=se["pressures_pa"],
                             allowed="[] unless wheel.model = hsstm")
        if se["slip_angles_deg"] and cfg["toe"]["command"] != "constant":
            raise InputError("slip angles replace the toe command", source=source,
                             key="toe.command", value=cfg["toe"]["command"],
                             allowed="constant with series.slip_angles_deg")
        if (se["load_noise_rel"] or se["slip_noise"]) and se["repeats"] < 2:
            raise InputError("noise without repeats: every level would be one noisy sample",
                             source=source, key="series.repeats", value=se["repeats"],
                             allowed=">= 2 with load_noise_rel or slip_noise > 0")
        if se["slip_noise"] and not se["slips"]:
            raise InputError("slip noise needs slip levels", source=source, key="series.slips",
                             value=[], allowed="a list of slips with series.slip_noise > 0")
        # no soils: the base [soil] (or rigid ground); no slips / angles / pressures: the base values
        soils = se["soils"] or [cfg["soil"]["name"]]
        levels = itertools.product(soils, se["loads_n"], se["pressures_pa"] or [None],
                                   se["slip_angles_deg"] or [None], se["slips"] or [None],
                                   range(se["repeats"]))
        rng = np.random.default_rng(cfg["scenario"]["seed"])
        #: ``((soil, load_n, slip), scenario)`` per case, and the full levels of each case
        self.cases, self.levels = [], []
        for k, (soil, load, pressure, angle, slip, rep) in enumerate(levels):
            # two draws per case whatever the options, so a case's noise depends only on its index
            u_load, u_slip = rng.standard_normal(2)
            c = copy.deepcopy(cfg)
            del c["series"]
            c["soil"]["name"] = soil
            applied = float(load) * (1.0 + se["load_noise_rel"] * float(u_load))
            c["rig"]["load_n"] = applied
            command = None
            if slip is not None:
                command = float(np.clip(slip + se["slip_noise"] * float(u_slip), -SLIP_LIMIT,
                                        SLIP_LIMIT))
                c["slip"]["value"] = command
                c["slip"]["command"] = "constant"
            if angle is not None:
                c["toe"]["angle_deg"] = -float(angle)
            if pressure is not None:
                c["wheel"]["pressure_pa"] = float(pressure)
            c["passes"]["count"] = 1
            level = {"case": k, "soil": soil, "load_n": float(load), "load_applied_n": applied,
                     "pressure_pa": None if pressure is None else float(pressure),
                     "slip_angle_deg": None if angle is None else float(angle),
                     "slip": None if slip is None else float(slip), "slip_command": command,
                     "repeat": rep}
            self.levels.append(level)
            self.cases.append(((soil, float(load), level["slip"]), SingleWheelRigScenario(c, source)))
        self.sweeping = not se["slips"] and not se["slip_angles_deg"] and not se["pressures_pa"]

    def _check_numbers(self, values, key, ok, allowed):
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not ok(v):
                raise InputError("value out of range", source=self.source, key=f"series.{key}",
                                 value=v, allowed=allowed)
        if len(set(values)) != len(values):
            raise InputError("repeated value (use series.repeats for repeated runs)",
                             source=self.source, key=f"series.{key}", value=values)

    def resolved_extra(self) -> dict:
        return {"cases": [dict(level) for level in self.levels],
                "soil_parameters": {key[0]: sc.resolved_extra()["soil_parameters"]
                                    for key, sc in self.cases}}

    @staticmethod
    def _tag(level, sc, se) -> str:
        ground = level["soil"] if sc.soil is not None else "rigid"
        tag = f"{ground}.W{level['load_n']:g}"
        if level["pressure_pa"] is not None:
            tag += f".P{level['pressure_pa'] / 1e3:g}kPa"
        if level["slip_angle_deg"] is not None:
            tag += f".alpha{level['slip_angle_deg']:g}"
        if level["slip"] is not None:
            tag += f".slip{level['slip']:g}"
        if se["repeats"] > 1:
            tag += f".rep{level['repeat']}"
        return tag

    def run(self, out_dir: Path) -> RunResult:
        metrics, channels, table = {}, {}, []
        sim = 0.0
        stepping = 0.0
        se = self.cfg["series"]
        hsstm_arrays = {}
        for level, (_, sc) in zip(self.levels, self.cases):
            k = level["case"]
            res = sc._run_pass(0)
            row = dict(level)
            if sc.soil is None:
                row["soil"] = "rigid ground"
            if sc.hsstm_params is not None:
                row["pressure_pa"] = float(sc.hsstm_params.pressure)
            row.update({m: res.metrics[m] for m in res.metrics})
            row.update({alias: res.metrics[m] for alias, m in CHANNEL_ALIASES.items()})
            toe = self.cfg["toe"]
            straight = level["slip_angle_deg"] == 0.0 if level["slip_angle_deg"] is not None \
                else toe["command"] == "constant" and toe["angle_deg"] == 0.0
            if se["steady_state_solver"] and level["slip"] is not None and sc.soil is not None \
                    and straight and sc.mf_params is None:
                row.update(self._solver(sc, level["soil"], row["load_applied_n"],
                                        level["slip_command"]))
            table.append(row)
            tag = self._tag(level, sc, se)
            for m in CASE_METRICS:
                metrics[f"{tag}.{m}"] = res.metrics[m]
            row["channels"] = res.channels
            for name, ch in res.channels.items():
                channels[f"case{k}.{name}"] = ch
            if res.field:
                row["field"] = res.field
            if res.hsstm is not None:
                row["hsstm"] = res.hsstm
                hsstm_arrays.update({f"case{k}.{n}": v for n, v in res.hsstm.items()})
            sim += res.metrics["sim_time_s"]
            stepping += res.stepping_wall_s
        if hsstm_arrays:
            write_npz_deterministic(out_dir / "hsstm_cases.npz", hsstm_arrays)
        if not self.cfg["scenario"]["plots"]:
            pass
        elif self.sweeping:
            plot_force_slip_loops(out_dir / "force_slip_loops.png",
                                  [(f"{r['soil']}, {r['load_n']:g} N", r["channels"]) for r in table])
        else:
            self._plots(out_dir, table)
        for row in table:
            for key in ("field", "channels", "hsstm", "solver_theta", "solver_sigma", "solver_tau"):
                row.pop(key, None)
        return RunResult(metrics=metrics, channels=channels, sim_time_s=sim,
                         extra={"series": table}, stepping_wall_s=stepping)

    def _solver(self, sc, soil, load, slip) -> dict:
        wp = sc.wheel_params
        if sc.hsstm_params is not None:   # the rigid wheel of the tire's size
            wp = RigidWheelParams(radius_m=sc.radius_m, width_m=sc.width_m,
                                  bulldozing=wp.bulldozing)
        bekker = self.cfg["series"]["solver_theta_m"] == "bekker"
        if wp.stress_distribution == "wong_reece" and bekker:
            raise InputError("a Wong-Reece stress distribution is checked against the Wong-Reece "
                             "solver", source=self.source, key="series.solver_theta_m",
                             value="bekker", allowed="wong_reece")
        kw = dict(theta_m_coeffs=(0.0, 0.0), rear_stress="unloading") if bekker else {}
        try:
            r = wong_reece.solve_wheel(load_soil(soil), wp.radius_m, wp.width_m, load, slip,
                                       bulldozing=wp.bulldozing, **kw)
        except InputError as exc:
            return {"solver_error": str(exc)}
        return {"solver_sinkage_m": r.sinkage_m, "solver_drawbar_pull_n": r.drawbar_pull_n,
                "solver_drawbar_pull_coefficient": r.dp_coefficient, "solver_torque_nm": r.torque_nm,
                "solver_torque_coefficient": r.torque_nm / (load * wp.radius_m),
                "solver_tractive_efficiency": r.tractive_efficiency,
                "solver_theta": r.theta, "solver_sigma": r.sigma, "solver_tau": r.tau}

    # ------------------------------------------------------------------ plots
    def _slip_key(self) -> str:
        return "slip_terra" if self.cfg["slip"]["definition"] == "terra" else "slip_ratio"

    @staticmethod
    def _groups(table, exclude: tuple[str, ...]) -> dict:
        """Rows grouped by every level except ``exclude`` and the repeat; label -> rows."""
        keys = [k for k in ("soil", "load_n", "pressure_pa", "slip_angle_deg", "slip")
                if k not in exclude]
        groups = {}
        for row in table:
            groups.setdefault(tuple(row[k] for k in keys), []).append(row)
        text = {"soil": str, "load_n": lambda v: f"{v:g} N",
                "pressure_pa": lambda v: f"{v / 1e3:g} kPa",
                "slip_angle_deg": lambda v: f"alpha {v:g} deg", "slip": lambda v: f"i {v * 100:g} %"}
        return {", ".join(text[k](v) for k, v in zip(keys, key) if v is not None): rows
                for key, rows in groups.items()}

    @staticmethod
    def _stats(rows, level_key, value):
        """Per level of ``level_key``: (level, mean x, std x, mean y, std y, n) over the repeats;
        ``value(row)`` gives (x, y)."""
        levels = sorted({r[level_key] for r in rows})
        out = []
        for lv in levels:
            xy = np.array([value(r) for r in rows if r[level_key] == lv], dtype=float)
            out.append((lv, xy[:, 0].mean(), xy[:, 0].std(), xy[:, 1].mean(), xy[:, 1].std(),
                        len(xy)))
        return np.array(out, dtype=float)

    def _plots(self, out_dir: Path, table: list[dict]) -> None:
        se = self.cfg["series"]
        repeats = se["repeats"] > 1
        if se["slips"]:
            self._plot_slip(out_dir, table, repeats)
        if len(se["slip_angles_deg"]) > 1:
            self._plot_angle(out_dir, table, repeats)
        if len(se["slips"]) > 1 and len(se["slip_angles_deg"]) > 1:
            self._plot_envelope(out_dir, table)
        if len(se["pressures_pa"]) > 1:
            self._plot_pressure(out_dir, table, repeats)
        self._plot_belts(out_dir, table)
        with_field = [r for r in table if "field" in r and r["repeat"] == 0]
        if with_field and len(with_field) <= 24:
            self._plot_stresses(out_dir, with_field)

    def _plot_slip(self, out_dir, table, repeats):
        labels = {"drawbar_pull_coefficient": "drawbar pull coefficient DP/W [-]",
                  "torque_coefficient": "torque coefficient T/(W R) [-]",
                  "sinkage_m": "sinkage [cm]", "tractive_efficiency": "tractive efficiency [-]"}
        sk = self._slip_key()
        fig, axes = plots.new_figure(2, 2, figsize=(10, 7.5))
        for ax, (m, lab) in zip(axes.flat, labels.items()):
            scale = 100.0 if m == "sinkage_m" else 1.0
            for name, rows in self._groups(table, ("slip",)).items():
                if repeats:    # measured slip and metric, mean +/- std over the repeats
                    st = self._stats(rows, "slip", lambda r: (r[sk], r[m]))
                    ax.errorbar(st[:, 1] * 100, st[:, 3] * scale, xerr=st[:, 2] * 100,
                                yerr=st[:, 4] * scale, fmt="o-", ms=4, capsize=3, label=name)
                    continue
                rows = sorted(rows, key=lambda r: r["slip"])
                x = [r["slip"] * 100 for r in rows]
                line, = ax.plot(x, [r[m] * scale for r in rows], "o-", label=name)
                if f"solver_{m}" in rows[0]:
                    ax.plot(x, [r.get(f"solver_{m}", np.nan) * scale for r in rows], "--",
                            color=line.get_color(), lw=0.9,
                            label="steady-state solver" if ax is axes[0, 0] else None)
            symbol = "i" if sk == "slip_terra" else "kappa"
            ax.set_xlabel(("measured " if repeats else "") + f"slip {symbol} [%]")
            ax.set_ylabel(lab)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("Single-wheel rig: dynamic runs (markers)" +
                     (", mean +/- std over repeats" if repeats else
                      " and steady-state solver (dashed, rigid wheel)"))
        plots.save(fig, out_dir / "drawbar_torque_sinkage_efficiency.png")

    def _plot_angle(self, out_dir, table, repeats):
        fig, axes = plots.new_figure(2, 2, figsize=(10, 7.5))
        quantities = (("lateral_force_n", "lateral force F_y [N] (W-axis)", 1.0),
                      ("aligning_moment_nm", "aligning moment M_z [N m]", 1.0),
                      ("longitudinal_force_n", "longitudinal force F_x [N] (W-axis)", 1.0),
                      ("sinkage_m", "sinkage [cm]", 100.0))
        for ax, (m, lab, scale) in zip(axes.flat, quantities):
            for name, rows in self._groups(table, ("slip_angle_deg",)).items():
                st = self._stats(rows, "slip_angle_deg",
                                 lambda r: (math.degrees(r["slip_angle_rad"]), r[m]))
                ax.errorbar(st[:, 1], st[:, 3] * scale, xerr=st[:, 2] if repeats else None,
                            yerr=st[:, 4] * scale if repeats else None, fmt="o-", ms=4,
                            capsize=3, label=name)
            ax.set_xlabel("measured slip angle alpha [deg] (ISO-W)")
            ax.set_ylabel(lab)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("Single-wheel rig against slip angle" +
                     (" (mean +/- std over repeats)" if repeats else ""))
        plots.save(fig, out_dir / "lateral_force_vs_slip_angle.png")

    def _plot_envelope(self, out_dir, table):
        fig, ax = plots.new_figure(figsize=(7.5, 6.5))
        for name, rows in self._groups(table, ("slip", "slip_angle_deg")).items():
            angles = sorted({r["slip_angle_deg"] for r in rows})
            for a in angles:
                st = self._stats([r for r in rows if r["slip_angle_deg"] == a], "slip",
                                 lambda r: (r["longitudinal_force_n"], r["lateral_force_n"]))
                ax.plot(st[:, 1], st[:, 3], "o-", ms=4, label=f"{name}, alpha {a:g} deg")
            slips = sorted({r["slip"] for r in rows})
            for s in slips:
                st = self._stats([r for r in rows if r["slip"] == s], "slip_angle_deg",
                                 lambda r: (r["longitudinal_force_n"], r["lateral_force_n"]))
                ax.plot(st[:, 1], st[:, 3], ":", color="0.5", lw=0.8)
                ax.annotate(f"i {s * 100:g} %", (st[-1, 1], st[-1, 3]), fontsize=7, color="0.4")
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.axvline(0.0, color="0.7", lw=0.6)
        ax.set_xlabel("F_x [N] (W-axis)")
        ax.set_ylabel("F_y [N] (W-axis)")
        ax.set_title("Combined slip on soil: F_x-F_y envelope (solid: constant alpha, dotted: "
                     "constant slip)", fontsize=9)
        ax.legend(fontsize=7)
        plots.save(fig, out_dir / "fx_fy_envelope.png")

    def _plot_pressure(self, out_dir, table, repeats):
        fig, axes = plots.new_figure(2, 2, figsize=(10, 7.5))
        quantities = (("patch_area_m2", "contact area [cm^2]", 1e4),
                      ("sinkage_m", "sinkage [cm]", 100.0),
                      ("drawbar_pull_n", "drawbar pull [N]", 1.0),
                      ("contact_pressure_max_pa", "peak contact pressure [kPa]", 1e-3))
        for ax, (m, lab, scale) in zip(axes.flat, quantities):
            for name, rows in self._groups(table, ("pressure_pa",)).items():
                st = self._stats(rows, "pressure_pa",
                                 lambda r: (r["pressure_pa"], r.get(m, np.nan)))
                ax.errorbar(st[:, 0] / 1e3, st[:, 3] * scale,
                            yerr=st[:, 4] * scale if repeats else None, fmt="o-", ms=4,
                            capsize=3, label=name)
            ax.set_xlabel("inflation pressure [kPa]")
            ax.set_ylabel(lab)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("HSSTM tire on soil against inflation pressure (steady means)")
        plots.save(fig, out_dir / "contact_vs_pressure.png")

    def _plot_belts(self, out_dir, table):
        rows = [r for r in table if "hsstm" in r and r["repeat"] == 0]
        if not rows or len(rows) > 24:
            return
        fig, ax = plots.new_figure(figsize=(9, 5))
        for r in rows:
            h = r["hsstm"]
            with np.errstate(invalid="ignore"):
                mean = np.nanmean(h["belt_radial_mean_m"], axis=1)
            ax.plot(np.degrees(h["belt_angle_rad"]), mean * 1e3, lw=1.1,
                    label=", ".join(p for p in self._level_text(r)))
        ax.set_xlim(-90, 90)
        ax.set_xlabel("angle from the bottom [deg] (+ = front)")
        ax.set_ylabel("radial belt deflection r_b - r [mm] (mean across the tread)")
        ax.set_title("Belt deflection, steady window means per case")
        ax.legend(fontsize=6)
        plots.save(fig, out_dir / "belt_deflection_cases.png")

    @staticmethod
    def _level_text(r) -> list[str]:
        out = [r["soil"]]
        if r["pressure_pa"] is not None:
            out.append(f"{r['pressure_pa'] / 1e3:g} kPa")
        if r["slip_angle_deg"] is not None:
            out.append(f"alpha {r['slip_angle_deg']:g}")
        if r["slip"] is not None:
            out.append(f"i {r['slip'] * 100:g} %")
        return out

    def _plot_stresses(self, out_dir, rows):
        fig, axes = plots.new_figure(1, 2, figsize=(11, 4.5), sharey=True)
        for row in rows:
            f = row["field"]
            th = np.degrees(f["theta"])
            lab = ", ".join(self._level_text(row))
            p1 = axes[0].plot(th, f["pressure"] / 1e3, ".", ms=2, label=lab)[0]
            axes[1].plot(th, f["shear"] / 1e3, ".", ms=2, color=p1.get_color(), label=lab)
            if "solver_theta" in row:
                ts = np.degrees(row["solver_theta"])
                axes[0].plot(ts, row["solver_sigma"] / 1e3, "-", color=p1.get_color(), lw=1)
                axes[1].plot(ts, row["solver_tau"] / 1e3, "-", color=p1.get_color(), lw=1)
        axes[0].set_title("normal stress (dots: dynamic rig, lines: solver)")
        axes[1].set_title("shear stress")
        for ax in axes:
            ax.set_xlabel("contact angle [deg] (+ = front)")
            ax.legend(fontsize=7)
        axes[0].set_ylabel("stress [kPa]")
        plots.save(fig, out_dir / "stress_vs_contact_angle.png")
