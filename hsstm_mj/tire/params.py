"""HSSTM tire parameter sets: the immutable :class:`TireParams` and its TOML loader.

A tire file (``data/tires/<name>.toml``) holds metadata strings and tables ``[geometry]``,
``[mass]``, ``[rating]`` (optional: nominal load and the pressure it is rated at), ``[inflation]``,
``[stiffness]``, ``[damping]``, ``[tread]``, ``[contact]``, ``[discretisation]``, ``[integration]``
and the optional ``[radial_table]``. Every physical value is
an inline table ``key = { value = ..., unit = "...", source = "..." }`` (the convention of
:mod:`hsstm_mj.params_io`); integers and names are bare. The loader converts every value to SI once
and checks it against :data:`PARAMETERS`; a bad value raises :class:`~hsstm_mj.errors.InputError`
naming the file, the key, the value and the allowed range.

Stiffness and damping of the sidewall and belt elements are *per unit circumferential length*
(N/m^2, N s/m^2) as in the dissertation's Tables 16/17 (SPEC section 3); the structure turns them
into element values (see :mod:`hsstm_mj.tire.structure`).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from hsstm_mj.errors import InputError
from hsstm_mj.params_io import check_range, read_toml, to_si, unit_dimension
from hsstm_mj.paths import TIRES_DIR

#: contact laws shipped with the structure (name -> kernel, see :mod:`hsstm_mj.tire.contact_numba`)
CONTACT_LAWS = ("rigid_bristle_coulomb", "rigid_viscous_coulomb")
#: treatments of the stiff circumferential extension (docs/tire_structure.md, "Integration")
CIRCUMFERENTIAL = ("implicit", "explicit")

# Units the tire files need beyond the shared registry of hsstm_mj.params_io (force, mass, time and
# the composite element units). Factor to SI and a dimension tag, as in params_io.
_EXTRA_UNITS: dict[str, tuple[float, str]] = {
    "N": (1.0, "force"),
    "kN": (1.0e3, "force"),
    "MN": (1.0e6, "force"),
    "kg": (1.0, "mass"),
    "g": (1.0e-3, "mass"),
    "N m^2": (1.0, "bending stiffness"),
    "N s/m^2": (1.0, "damping/length"),
    "kN s/m^2": (1.0e3, "damping/length"),
    "N s": (1.0, "damping force"),
    "kN s": (1.0e3, "damping force"),
    "N m^2 s": (1.0, "bending damping"),
    "s": (1.0, "time"),
    "ms": (1.0e-3, "time"),
    "m/s^2": (1.0, "acceleration"),
}


def _convert(value, unit, *, source, key, dimension):
    """``params_io.to_si`` extended by :data:`_EXTRA_UNITS` (tire-only units)."""
    if isinstance(unit, str) and unit in _EXTRA_UNITS:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(float(value)):
            raise InputError("value must be a finite number", source=source, key=key, value=value,
                             allowed="a finite TOML integer or float")
        factor, dim = _EXTRA_UNITS[unit]
        if dim != dimension:
            raise InputError(f"unit {unit!r} has dimension {dim!r}, expected {dimension!r}",
                             source=source, key=key, value=unit, allowed=_units_of(dimension))
        return float(value) * factor
    try:
        unit_dimension(unit, source=source, key=key)
    except InputError:
        raise InputError("unknown unit", source=source, key=key, value=unit,
                         allowed=_units_of(dimension)) from None
    return to_si(value, unit, source=source, key=key, dimension=dimension)


def _units_of(dimension: str) -> str:
    from hsstm_mj.params_io import known_units
    units = [u for u in known_units() if unit_dimension(u) == dimension]
    units += [u for u, (_, d) in _EXTRA_UNITS.items() if d == dimension]
    return ", ".join(repr(u) for u in units)


@dataclass(frozen=True)
class _Spec:
    table: str
    dimension: str
    lo: float | None
    hi: float | None
    lo_open: bool = False
    hi_open: bool = False
    required: bool = True
    default: float | None = None
    si_unit: str = ""


def _p(table, dim, lo, hi, lo_open=False, hi_open=False, required=True, default=None, si=""):
    return _Spec(table, dim, lo, hi, lo_open, hi_open, required, default, si)


_INF = math.inf
#: Every numeric parameter: table, dimension, SI range, required?, default, SI unit.
PARAMETERS: dict[str, _Spec] = {
    # geometry
    "unloaded_radius": _p("geometry", "length", 0.05, 3.0, True, False, si="m"),
    "belt_width": _p("geometry", "length", 0.02, 2.0, True, False, si="m"),
    "rim_radius": _p("geometry", "length", 0.02, 2.0, True, False, si="m"),
    "tread_thickness": _p("geometry", "length", 0.0, 0.2, True, False, si="m"),
    # mass
    "tire_mass": _p("mass", "mass", 0.0, 5000.0, True, False, si="kg"),
    "belt_mass": _p("mass", "mass", 0.0, 5000.0, True, False, si="kg"),
    # rating (the load the static checks call "rated"; 0 = not known)
    "nominal_load": _p("rating", "force", 0.0, 1.0e6, required=False, default=0.0, si="N"),
    "rating_pressure": _p("rating", "pressure", 0.0, 5.0e6, required=False, default=0.0, si="Pa"),
    # inflation
    "pressure": _p("inflation", "pressure", 0.0, 5.0e6, si="Pa"),
    "reference_pressure": _p("inflation", "pressure", 0.0, 5.0e6, True, False, si="Pa"),
    "a1": _p("inflation", "dimensionless", None, None, required=False, default=1.0, si="-"),
    "a2": _p("inflation", "dimensionless", None, None, required=False, default=0.0, si="-"),
    # stiffness per unit circumferential length (sidewall = whole section, split on two sidewalls)
    "k_sr": _p("stiffness", "pressure", 0.0, 1.0e9, si="N/m^2"),
    "k_st": _p("stiffness", "pressure", 0.0, 1.0e9, si="N/m^2"),
    "k_sl": _p("stiffness", "pressure", 0.0, 1.0e9, si="N/m^2"),
    "k_br": _p("stiffness", "pressure", 0.0, 1.0e10, si="N/m^2"),
    "k_bt": _p("stiffness", "pressure", 0.0, 1.0e10, si="N/m^2"),
    "k_bl": _p("stiffness", "pressure", 0.0, 1.0e10, si="N/m^2"),
    "ea": _p("stiffness", "force", 0.0, 1.0e10, True, False, si="N"),
    "ei": _p("stiffness", "bending stiffness", 0.0, 1.0e6, si="N m^2"),
    "ei_lat": _p("stiffness", "bending stiffness", 0.0, 1.0e7, required=False, default=0.0,
                 si="N m^2"),
    # damping per unit circumferential length
    "c_sr": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_st": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_sl": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_br": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_bt": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_bl": _p("damping", "damping/length", 0.0, 1.0e7, si="N s/m^2"),
    "c_ea": _p("damping", "damping force", 0.0, 1.0e7, si="N s"),
    "c_ei": _p("damping", "bending damping", 0.0, 1.0e4, si="N m^2 s"),
    # tread (brush) per unit contact area
    "k_tread_radial": _p("tread", "force/volume", 0.0, 1.0e12, True, False, si="N/m^3"),
    "k_tread_long": _p("tread", "force/volume", 0.0, 1.0e12, True, False, si="N/m^3"),
    "k_tread_lat": _p("tread", "force/volume", 0.0, 1.0e12, True, False, si="N/m^3"),
    # contact law
    "mu": _p("contact", "dimensionless", 0.0, 5.0, si="-"),
    "k_penalty": _p("contact", "force/volume", 0.0, 1.0e13, True, False, si="N/m^3"),
    "c_penalty": _p("contact", "damping", 0.0, 1.0e10, si="N s/m^3"),
    "v_reg": _p("contact", "speed", 0.0, 10.0, True, False, required=False, default=0.05,
                si="m/s"),
    # integration
    "safety": _p("integration", "dimensionless", 0.0, 1.0, True, False, required=False,
                 default=0.8, si="-"),
    "max_substep": _p("integration", "time", 0.0, 0.1, True, False, required=False,
                      default=0.002, si="s"),
    # theta >= 0.55: with theta = 1/2 the belt's approximate factorisation is weakly unstable
    # (an undamped tire's energy grows after ~1.5 s; docs/tire_structure.md, "Integration")
    "theta": _p("integration", "dimensionless", 0.55, 1.0, required=False, default=0.6, si="-"),
    "gravity": _p("integration", "acceleration", 0.0, 100.0, required=False, default=9.81,
                  si="m/s^2"),
}

#: Integer parameters: table, lower bound, upper bound, default (None = required), extra rule.
INTEGERS: dict[str, tuple[str, int, int, int | None]] = {
    "n_seg": ("discretisation", 12, 2000, None),
    "n_elm": ("discretisation", 3, 51, None),
    "n_elm_ref": ("discretisation", 3, 51, None),
    "n_tread_circ": ("tread", 1, 10, None),
    "n_tread_lat": ("tread", 1, 10, None),
}
#: Name parameters: table, allowed values, default.
NAMES: dict[str, tuple[str, tuple[str, ...], str | None]] = {
    "law": ("contact", CONTACT_LAWS, None),
    "circumferential": ("integration", CIRCUMFERENTIAL, "implicit"),
}
_TOP_TEXT = ("name", "source", "description", "size")
_TABLES = ("geometry", "mass", "rating", "inflation", "stiffness", "damping", "tread", "contact",
           "discretisation", "integration", "radial_table")
_VALUE_KEYS = {"value", "unit", "source", "note"}
_TABLE_VALUE_KEYS = {"values", "unit", "source", "note"}


@dataclass(frozen=True)
class RadialTable:
    """Load-deflection curves of the sidewall radial element, SPEC section 3 (hyperelasticity, 3.4).

    ``deflection`` is the radial compression of the sidewall [m] (negative = extension), and
    ``loading`` / ``unloading`` the radial force per unit circumferential length of the whole section
    [N/m] at the reference pressure, on the loading and the unloading branch. Values outside the
    table continue with the slope of the last interval. ``blend_speed`` [m/s] is the compression
    rate over which the branch selection is smoothed (``tanh(rate / blend_speed)``).
    """

    deflection: tuple[float, ...]
    loading: tuple[float, ...]
    unloading: tuple[float, ...]
    blend_speed: float

    def arrays(self) -> np.ndarray:
        return np.array([self.deflection, self.loading, self.unloading], dtype=np.float64)


@dataclass(frozen=True)
class TireParams:
    """One HSSTM tire, all values SI (m, kg, N, Pa, s). Build with :func:`load_tire`.

    Field names are the file keys (:data:`PARAMETERS`, :data:`INTEGERS`, :data:`NAMES`).
    ``notes`` maps a key to the provenance written next to it in the file.
    """

    name: str
    unloaded_radius: float
    belt_width: float
    rim_radius: float
    tread_thickness: float
    tire_mass: float
    belt_mass: float
    pressure: float
    reference_pressure: float
    k_sr: float
    k_st: float
    k_sl: float
    k_br: float
    k_bt: float
    k_bl: float
    ea: float
    ei: float
    c_sr: float
    c_st: float
    c_sl: float
    c_br: float
    c_bt: float
    c_bl: float
    c_ea: float
    c_ei: float
    k_tread_radial: float
    k_tread_long: float
    k_tread_lat: float
    mu: float
    k_penalty: float
    c_penalty: float
    n_seg: int
    n_elm: int
    n_elm_ref: int
    n_tread_circ: int
    n_tread_lat: int
    law: str
    a1: float = 1.0
    a2: float = 0.0
    nominal_load: float = 0.0
    rating_pressure: float = 0.0
    ei_lat: float = 0.0
    v_reg: float = 0.05
    safety: float = 0.8
    max_substep: float = 0.002
    gravity: float = 9.81
    theta: float = 0.6
    circumferential: str = "implicit"
    radial_table: RadialTable | None = None
    source: str = ""
    description: str = ""
    size: str = ""
    path: str | None = None
    notes: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        _validate(self, self.path or f"TireParams({self.name})")

    @property
    def belt_radius(self) -> float:
        """Radius of the belt masses, ``unloaded_radius - tread_thickness`` [m]."""
        return self.unloaded_radius - self.tread_thickness

    @property
    def pressure_factor(self) -> float:
        """SPEC (49): ``a1 + a2 P / P_ref`` scaling the sidewall radial stiffness."""
        return self.a1 + self.a2 * self.pressure / self.reference_pressure

    def replace(self, **changes) -> "TireParams":
        """Copy with ``changes`` (SI values, or ``"<number> <unit>"`` strings), re-validated."""
        source = f"{self.path or self.name} (override)"
        conv = {}
        for key, val in changes.items():
            if key in PARAMETERS:
                conv[key] = _parse_override(val, key, source)
            elif key in INTEGERS:
                if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
                    raise InputError("must be an integer", source=source, key=key, value=val)
                conv[key] = int(val)
            elif key in NAMES or key in _TOP_TEXT or key == "radial_table":
                conv[key] = val
            else:
                raise InputError("unknown tire parameter", source=source, key=key,
                                 allowed=", ".join(list(PARAMETERS) + list(INTEGERS) + list(NAMES)))
        return dataclasses.replace(self, **conv, path=source)


def _parse_override(val, key, source):
    spec = PARAMETERS[key]
    if isinstance(val, str):
        parts = val.split(None, 1)
        try:
            num = float(parts[0])
        except (ValueError, IndexError):
            raise InputError("override must be '<number> <unit>'", source=source, key=key,
                             value=val) from None
        unit = parts[1].strip() if len(parts) > 1 else spec.si_unit
        return _convert(num, unit, source=source, key=key, dimension=spec.dimension)
    if isinstance(val, bool) or not isinstance(val, (int, float, np.floating)):
        raise InputError("value must be a number", source=source, key=key, value=val)
    return float(val)


def _validate(p: TireParams, source: str) -> None:
    for key, spec in PARAMETERS.items():
        check_range(float(getattr(p, key)), lo=spec.lo, hi=spec.hi, lo_open=spec.lo_open,
                    hi_open=spec.hi_open, source=source, key=key, unit=spec.si_unit)
    for key, (_, lo, hi, _) in INTEGERS.items():
        v = getattr(p, key)
        if not (lo <= v <= hi):
            raise InputError("integer out of range", source=source, key=key, value=v,
                             allowed=f"{lo} <= {key} <= {hi}")
    for key in ("n_elm", "n_elm_ref"):
        if getattr(p, key) % 2 == 0:
            raise InputError("must be odd (a mass on the centre line, SPEC (44)-(47))",
                             source=source, key=key, value=getattr(p, key), allowed="odd, >= 3")
    for key, (_, allowed, _) in NAMES.items():
        if getattr(p, key) not in allowed:
            raise InputError("unknown choice", source=source, key=key, value=getattr(p, key),
                             allowed=", ".join(allowed))
    if p.belt_radius <= p.rim_radius * 1.02:
        raise InputError("belt radius (unloaded_radius - tread_thickness) must exceed the rim radius "
                         "by 2 %", source=source, key="rim_radius", value=p.rim_radius,
                         allowed=f"< {p.belt_radius / 1.02:.4g} m")
    if p.belt_mass > p.tire_mass:
        raise InputError("belt mass exceeds the tire mass", source=source, key="belt_mass",
                         value=p.belt_mass, allowed=f"<= tire_mass = {p.tire_mass} kg")
    if p.pressure_factor <= 0.0:
        raise InputError("pressure factor a1 + a2 P/P_ref must be positive (SPEC (49))",
                         source=source, key="a2", value=p.a2)
    t = p.radial_table
    if t is not None:
        d = np.asarray(t.deflection)
        if len(d) < 2 or np.any(np.diff(d) <= 0):
            raise InputError("deflections must be strictly increasing, at least 2 points",
                             source=source, key="radial_table.deflection", value=list(d))
        for name in ("loading", "unloading"):
            arr = np.asarray(getattr(t, name))
            if arr.shape != d.shape or not np.all(np.isfinite(arr)):
                raise InputError("needs one finite value per deflection", source=source,
                                 key=f"radial_table.{name}", value=len(arr),
                                 allowed=f"{len(d)} values")
            if np.any(np.diff(arr) <= 0):
                raise InputError("force must increase with deflection (positive tangent stiffness)",
                                 source=source, key=f"radial_table.{name}", value=list(arr))
        if not (t.blend_speed > 0 and math.isfinite(t.blend_speed)):
            raise InputError("must be positive", source=source, key="radial_table.blend_speed",
                             value=t.blend_speed, allowed="> 0 m/s")


def _read_value(entry, key, source, dimension):
    if not isinstance(entry, dict):
        raise InputError("a physical value needs an inline table with value and unit",
                         source=source, key=key, value=entry,
                         allowed="{ value = <number>, unit = \"<unit>\" }")
    extra = set(entry) - _VALUE_KEYS
    if extra or "value" not in entry or "unit" not in entry:
        raise InputError("value table needs 'value' and 'unit' (optional 'source', 'note')",
                         source=source, key=key, value=sorted(entry))
    return _convert(entry["value"], entry["unit"], source=source, key=key, dimension=dimension)


def _read_list(entry, key, source, dimension):
    if not isinstance(entry, dict) or set(entry) - _TABLE_VALUE_KEYS or "values" not in entry \
            or "unit" not in entry or not isinstance(entry["values"], list):
        raise InputError("a curve needs an inline table with a 'values' list and a 'unit'",
                         source=source, key=key, allowed="{ values = [...], unit = \"<unit>\" }")
    return tuple(_convert(v, entry["unit"], source=source, key=f"{key}[{i}]", dimension=dimension)
                 for i, v in enumerate(entry["values"]))


def load_tire(name_or_path: str | Path) -> TireParams:
    """Load a tire parameter file.

    Parameters
    ----------
    name_or_path : str or Path
        A file path, or the stem of a file in ``data/tires`` (e.g. ``"michelin_ltx_235_85r16"``).

    Returns
    -------
    TireParams
        SI values; raises InputError on a bad file (naming file, key, value, allowed range).
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = TIRES_DIR / f"{name_or_path}.toml"
    source = str(path)
    raw = read_toml(path)
    unknown = set(raw) - set(_TOP_TEXT) - set(_TABLES)
    if unknown:
        raise InputError("unknown top-level key", source=source, key=sorted(unknown)[0],
                         allowed=", ".join(_TOP_TEXT + _TABLES))
    for t in _TABLES:
        if t in raw and not isinstance(raw[t], dict):
            raise InputError("must be a table", source=source, key=t, value=raw[t])
    known_in = {t: set() for t in _TABLES}
    for k, s in PARAMETERS.items():
        known_in[s.table].add(k)
    for k, (t, *_rest) in INTEGERS.items():
        known_in[t].add(k)
    for k, (t, *_rest) in NAMES.items():
        known_in[t].add(k)
    known_in["radial_table"] = {"deflection", "loading", "unloading", "blend_speed"}
    for t in _TABLES:
        for k in raw.get(t, {}):
            if k not in known_in[t]:
                raise InputError("unknown key", source=source, key=f"{t}.{k}",
                                 allowed=", ".join(sorted(known_in[t])))
    kw: dict = {}
    notes: dict[str, str] = {}
    for key, spec in PARAMETERS.items():
        table = raw.get(spec.table, {})
        dotted = f"{spec.table}.{key}"
        if key not in table:
            if spec.required:
                raise InputError("missing parameter", source=source, key=dotted,
                                 allowed=f"{{ value = <number>, unit = \"<{spec.dimension} unit>\" }}")
            kw[key] = spec.default
            continue
        kw[key] = _read_value(table[key], dotted, source, spec.dimension)
        note = " ".join(str(table[key][f]) for f in ("source", "note") if f in table[key])
        if note:
            notes[key] = note
    for key, (tname, lo, hi, default) in INTEGERS.items():
        table = raw.get(tname, {})
        dotted = f"{tname}.{key}"
        if key not in table:
            if default is None:
                raise InputError("missing integer parameter", source=source, key=dotted,
                                 allowed=f"{lo} .. {hi}")
            kw[key] = default
            continue
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise InputError("must be an integer", source=source, key=dotted, value=v,
                             allowed=f"{lo} .. {hi}")
        kw[key] = v
    for key, (tname, allowed, default) in NAMES.items():
        table = raw.get(tname, {})
        v = table.get(key, default)
        if v is None:
            raise InputError("missing choice", source=source, key=f"{tname}.{key}",
                             allowed=", ".join(allowed))
        kw[key] = v
    if "radial_table" in raw:
        rt = raw["radial_table"]
        for k in ("deflection", "loading", "unloading", "blend_speed"):
            if k not in rt:
                raise InputError("missing key", source=source, key=f"radial_table.{k}")
        kw["radial_table"] = RadialTable(
            deflection=_read_list(rt["deflection"], "radial_table.deflection", source, "length"),
            loading=_read_list(rt["loading"], "radial_table.loading", source, "force/length"),
            unloading=_read_list(rt["unloading"], "radial_table.unloading", source, "force/length"),
            blend_speed=_read_value(rt["blend_speed"], "radial_table.blend_speed", source, "speed"))
    for k in _TOP_TEXT:
        v = raw.get(k, "")
        if not isinstance(v, str):
            raise InputError("must be a string", source=source, key=k, value=v)
        kw[k] = v
    if not kw["name"]:
        kw["name"] = path.stem
    return TireParams(**kw, path=source, notes=notes)


def available_tires() -> list[str]:
    """Stems of the tire files shipped in ``data/tires``."""
    return sorted(p.stem for p in TIRES_DIR.glob("*.toml"))
