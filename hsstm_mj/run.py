"""``hsstm run``: resolve a scenario, simulate, and write a complete output folder atomically.

The folder holds ``config.resolved.json``, ``summary.json``, ``timeseries.npz`` and the plots. It is
built in a hidden sibling folder and renamed into place only when everything is written, so a bad
input or a crash never leaves a half-written output directory behind.

``timeseries.npz`` is written with fixed zip timestamps, so two runs of the same scenario and seed
give bit-identical files.
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import time
import zipfile
from pathlib import Path

import numpy as np

from hsstm_mj import __version__
from hsstm_mj.errors import InputError
from hsstm_mj.scenario import (RunResult, find_scenario, read_scenario_file, resolve, units_of)

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_npz_deterministic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez`` equivalent whose bytes depend only on the arrays (sorted names, fixed dates)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.ascontiguousarray(arrays[name]), allow_pickle=False)


def package_versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"hsstm-mj": __version__, "python": platform.python_version()}
    for name in ("mujoco", "numba", "numpy", "scipy", "matplotlib", "dm-control"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def prepare(scenario: str | Path | dict, overrides: list[str] | None = None, seed: int | None = None):
    """Resolve a scenario (path, shipped name, or an already-parsed dict) into a runnable object.

    All input validation happens here, before any output is created.
    """
    if isinstance(scenario, dict):
        raw, source = scenario, "<scenario dict>"
    else:
        path = find_scenario(scenario)
        raw, source = read_scenario_file(path), str(path)
    overrides = list(overrides or [])
    if seed is not None:
        overrides.append(f"scenario.seed={int(seed)}")
    cls, cfg = resolve(raw, overrides, source)
    return cls(cfg, source)


def resolved_config(sc) -> dict:
    units = units_of(type(sc))
    out = {section: ({key: {"value": value, "unit": units[section][key]}
                      for key, value in entries.items()} if section in units else entries)
           for section, entries in sc.cfg.items()}
    out.update(sc.resolved_extra())
    return _jsonable(out)


def run_scenario(scenario, out_dir: str | Path, overrides: list[str] | None = None,
                 seed: int | None = None, *, quiet: bool = True, video=None) -> dict:
    """Run one scenario and write its output folder; returns the summary dict.

    ``video`` (:class:`hsstm_mj.viz.render.VideoOptions`) also films the run into the folder; it
    only reads the simulation, so the results are the same with and without it.

    Raises :class:`~hsstm_mj.errors.InputError` for bad input (nothing written) and
    :class:`~hsstm_mj.errors.SimulationBlowUp` for numerical failure (nothing written).
    """
    sc = prepare(scenario, overrides, seed)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("output path exists and is not a directory", source=str(out_dir))
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.parent / f".{out_dir.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    observer = None
    try:
        if video is not None:
            from hsstm_mj.viz.render import add_video_observer

            observer = add_video_observer(sc, tmp, video)  # checks imageio and GL first
        t0 = time.perf_counter()
        result: RunResult = sc.run(tmp)
        wall = time.perf_counter() - t0
        if observer is not None:
            observer.finalize()
        arrays = {name: np.asarray(ch.values) for name, ch in result.channels.items()}
        write_npz_deterministic(tmp / "timeseries.npz", arrays)
        with open(tmp / "config.resolved.json", "w") as fh:
            json.dump(resolved_config(sc), fh, indent=2, sort_keys=True)
        summary = {
            "status": "ok",
            "scenario": sc.cfg["scenario"]["name"],
            "kind": sc.cfg["scenario"]["kind"],
            "seed": sc.cfg["scenario"]["seed"],
            "metrics": _jsonable(result.metrics),
            "channels": {name: {"unit": ch.unit, "frame": ch.frame, "doc": ch.doc}
                         for name, ch in result.channels.items()},
            "sim_time_s": result.sim_time_s,
            "wall_time_s": wall,
            "rtf": wall / result.sim_time_s if result.sim_time_s > 0 else None,
            "rtf_stepping": (result.stepping_wall_s / result.sim_time_s
                             if result.stepping_wall_s is not None and result.sim_time_s > 0
                             else None),
            "versions": package_versions(),
            "plots": sorted(p.name for p in tmp.glob("*.png")),
        }
        for k, v in result.extra.items():
            summary[k] = _jsonable(v)
        with open(tmp / "summary.json", "w") as fh:
            json.dump(summary, fh, indent=2, sort_keys=True)
        if out_dir.exists():
            old = out_dir.parent / f".{out_dir.name}.old-{os.getpid()}"
            out_dir.rename(old)
            tmp.rename(out_dir)
            shutil.rmtree(old)
        else:
            tmp.rename(out_dir)
    except BaseException:
        if observer is not None:
            observer.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if not quiet:
        print_summary(summary, out_dir)
    return summary


def print_summary(summary: dict, out_dir: Path) -> None:
    print(f"scenario {summary['scenario']} ({summary['kind']}): {summary['status']}")
    rtf = f"rtf {summary['rtf']:.3f}" if summary["rtf"] is not None else "static analysis"
    if summary.get("rtf_stepping") is not None:
        rtf += f"; time stepping alone {summary['rtf_stepping']:.3f}"
    print(f"  simulated {summary['sim_time_s']:.3f} s in {summary['wall_time_s']:.2f} s ({rtf})")
    for k, v in summary["metrics"].items():
        print(f"  {k:32s} {v:.6g}" if isinstance(v, float) else f"  {k:32s} {v}")
    print(f"  outputs in {out_dir}: {', '.join(summary['plots'])}")
