"""Scenario files: TOML in, a validated and fully resolved configuration out.

A scenario file names its ``kind`` (which rig or analysis runs it) and sets keys of that kind's
schema. Every key has a default, a unit (in its name too, ``radius_m``) and an allowed range or set of
choices; unknown keys are errors, so a typo never silently falls back to a default.

``--set section.key=value`` overrides are parsed as TOML values (``--set soil.name="muskeg"`` or
``--set soil.name=muskeg`` both work) and validated like the file.
"""
from __future__ import annotations

import abc
import importlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hsstm_mj.errors import InputError
from hsstm_mj.paths import SCENARIOS_DIR

#: scenario kind -> "module:Class"
SCENARIO_KINDS: dict[str, str] = {
    "bevameter": "hsstm_mj.rigs.bevameter:BevameterScenario",
    "single_wheel_rig": "hsstm_mj.rigs.single_wheel:SingleWheelRigScenario",
    "single_wheel_series": "hsstm_mj.rigs.series:SingleWheelSeriesScenario",
    "tire_analysis": "hsstm_mj.tire.analysis:TireAnalysisScenario",
    "vehicle": "hsstm_mj.vehicle.scenario:VehicleScenario",
}


@dataclass(frozen=True)
class Param:
    """One schema entry: default, unit, range or choices, description."""

    default: Any
    unit: str = "-"
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    doc: str = ""
    lo_open: bool = False

    def check(self, value, *, source: str, key: str):
        d = self.default
        if self.choices is not None:
            if value not in self.choices:
                raise InputError("value not allowed", source=source, key=key, value=value,
                                 allowed=", ".join(map(str, self.choices)))
            return value
        if isinstance(d, bool):
            if not isinstance(value, bool):
                raise InputError("must be true or false", source=source, key=key, value=value)
            return value
        if isinstance(d, (int, float)) and not isinstance(d, bool):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError("must be a number", source=source, key=key, value=value,
                                 allowed=self.range_text())
            value = float(value) if isinstance(d, float) else value
            if isinstance(d, int) and not float(value).is_integer():
                raise InputError("must be a whole number", source=source, key=key, value=value)
            if isinstance(d, int):
                value = int(value)
            if not math.isfinite(value):
                raise InputError("must be finite", source=source, key=key, value=value)
            low_bad = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
            if low_bad or (self.hi is not None and value > self.hi):
                raise InputError("out of range", source=source, key=key, value=value,
                                 allowed=self.range_text())
            return value
        if isinstance(d, str):
            if not isinstance(value, str):
                raise InputError("must be a string", source=source, key=key, value=value)
            return value
        if isinstance(d, list):
            if not isinstance(value, list):
                raise InputError("must be a list", source=source, key=key, value=value)
            return value
        return value

    def range_text(self) -> str:
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.lo_open else '['}{lo}, {hi}] {self.unit}".strip()


@dataclass(frozen=True)
class FreeTable:
    """A schema section taken as given (nested tables allowed) and validated by the scenario kind
    itself, e.g. ``[road]`` (validated by :func:`hsstm_mj.terrain.roads.make_road`)."""

    doc: str = ""


#: keys every scenario has
COMMON_SCHEMA: dict[str, Param] = {
    "kind": Param("", doc="which rig or analysis runs the scenario"),
    "name": Param("", doc="scenario name (file stem by default)"),
    "description": Param("", doc="one line for `hsstm list`"),
    "seed": Param(0, lo=0, doc="seed of every random draw (noise, repeats)"),
    "duration_s": Param(1.0, "s", lo=0.0, hi=1e5, lo_open=True, doc="simulated time"),
    "timestep_s": Param(1e-3, "s", lo=1e-6, hi=0.01, doc="MuJoCo step"),
    "log_every": Param(1, lo=1, doc="record every n-th step"),
    "plots": Param(True, doc="write the PNG plots (false for large sweeps: metrics and time "
                             "series only)"),
}


@dataclass
class Channel:
    """A recorded time series (one value per logged step)."""

    values: np.ndarray
    unit: str
    frame: str = "-"
    doc: str = ""


@dataclass
class RunResult:
    """What a scenario run returns to :func:`hsstm_mj.run.run_scenario`."""

    metrics: dict[str, float]
    channels: dict[str, Channel]
    sim_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)
    #: wall time of the time stepping alone [s] (no set-up, no plots); None if not measured
    stepping_wall_s: float | None = None


class Scenario(abc.ABC):
    """Base class of every runnable scenario kind.

    Subclasses define ``SCHEMA`` (section -> key -> :class:`Param`) and :meth:`run`.
    The resolved configuration is ``self.cfg`` (nested dict, SI values).
    """

    kind: str = ""
    SCHEMA: dict[str, dict[str, Param]] = {}

    def __init__(self, cfg: dict, source: str):
        self.cfg = cfg
        self.source = source
        #: callables ``observer(scenario, model, data)`` run after every MuJoCo step (video frames,
        #: live viewer); they must only read the simulation, never change it
        self.observers: list = []
        #: the terrain of the run (set by subclasses) and its MuJoCo hfield mirrors, for rendering
        self.terrain = None
        self.hfield_mirrors: list = []

    def notify(self, model, data) -> None:
        """Call the observers after a step (cheap when there are none)."""
        for obs in self.observers:
            obs(self, model, data)

    @abc.abstractmethod
    def run(self, out_dir: Path) -> RunResult:
        """Simulate, write plots into ``out_dir`` and return metrics and channels."""

    def resolved_extra(self) -> dict:
        """Extra resolved parameters (e.g. the full soil parameter set) for config.resolved.json."""
        return {}


def scenario_class(kind: str, source: str = "scenario") -> type[Scenario]:
    if kind not in SCENARIO_KINDS:
        raise InputError("unknown scenario kind", source=source, key="scenario.kind", value=kind,
                         allowed=", ".join(sorted(SCENARIO_KINDS)))
    mod, cls = SCENARIO_KINDS[kind].split(":")
    return getattr(importlib.import_module(mod), cls)


def find_scenario(name_or_path: str | Path) -> Path:
    """A path, or the stem of a file in ``scenarios/``."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.exists():
        return p
    cand = SCENARIOS_DIR / f"{p.stem if p.suffix == '.toml' else name_or_path}.toml"
    if cand.exists():
        return cand
    names = sorted(q.stem for q in SCENARIOS_DIR.glob("*.toml"))
    raise InputError("no such scenario file", source=str(name_or_path),
                     allowed="a .toml path or one of: " + ", ".join(names))


def read_scenario_file(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML: {exc}", source=str(path)) from exc
    except OSError as exc:
        raise InputError(f"cannot read: {exc}", source=str(path)) from exc


def parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise InputError("override must look like section.key=value", source="--set", value=text)
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise InputError("override key must be section.key", source="--set", key=key)
    return parts, value


def resolve(raw: dict, overrides: list[str] | None, source: str) -> tuple[type[Scenario], dict]:
    """Merge schema defaults, the file and ``--set`` overrides; validate every key."""
    if "scenario" not in raw or "kind" not in raw["scenario"]:
        raise InputError("missing [scenario] kind", source=source, key="scenario.kind",
                         allowed=", ".join(sorted(SCENARIO_KINDS)))
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in raw.items()}
    for text in overrides or []:
        parts, value = parse_override(text)
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise InputError("not a table", source="--set", key=".".join(parts))
        node[parts[-1]] = value
    cls = scenario_class(data["scenario"]["kind"], source)
    schema = {"scenario": COMMON_SCHEMA, **cls.SCHEMA}
    cfg: dict[str, dict] = {}
    for section, entries in data.items():
        if section not in schema:
            raise InputError("unknown section", source=source, key=section,
                             allowed=", ".join(sorted(schema)))
        if not isinstance(entries, dict):
            raise InputError("must be a table", source=source, key=section)
        if isinstance(schema[section], FreeTable):
            continue
        for key in entries:
            if key not in schema[section]:
                raise InputError("unknown key", source=source, key=f"{section}.{key}",
                                 allowed=", ".join(sorted(schema[section])))
    for section, params in schema.items():
        given = data.get(section, {})
        if isinstance(params, FreeTable):
            cfg[section] = given
            continue
        cfg[section] = {key: prm.check(given[key], source=source, key=f"{section}.{key}")
                        if key in given else prm.default for key, prm in params.items()}
    if not cfg["scenario"]["name"]:
        cfg["scenario"]["name"] = Path(source).stem
    return cls, cfg


def units_of(cls: type[Scenario]) -> dict[str, dict[str, str]]:
    schema = {"scenario": COMMON_SCHEMA, **cls.SCHEMA}
    return {s: {k: p.unit for k, p in params.items()} for s, params in schema.items()
            if not isinstance(params, FreeTable)}


def list_scenarios() -> list[tuple[str, str, str]]:
    """(name, kind, description) of every shipped scenario."""
    out = []
    for p in sorted(SCENARIOS_DIR.glob("*.toml")):
        raw = read_scenario_file(p)
        sc = raw.get("scenario", {})
        out.append((p.stem, sc.get("kind", "?"), sc.get("description", "")))
    return out
