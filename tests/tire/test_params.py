"""Tire parameter files: SI conversion and clear errors (file, key, value, allowed range).

Reference: the numbers written in the shipped files and the unit factors (exact arithmetic).
"""
import math

import pytest

from hsstm_mj.errors import InputError
from hsstm_mj.tire.params import available_tires, load_tire


def test_shipped_files_load_and_convert(ltx, ref205, generic225):
    assert set(available_tires()) >= {"michelin_ltx_235_85r16", "reference_205_60r15",
                                      "generic_225_60r18"}
    assert ltx.unloaded_radius == pytest.approx(0.40295)        # 402.95 mm
    assert ltx.pressure == pytest.approx(200e3)                  # 200 kPa
    assert ltx.k_st == pytest.approx(2.921e5)                    # Table 17, N/m^2
    assert ltx.ea == pytest.approx(4.12e6)                       # Table 16
    assert ltx.radial_table.loading[-1] == pytest.approx(12597.05)   # kN/m -> N/m
    assert ltx.c_penalty == pytest.approx(1.25e5)                   # kPa s/m -> N s/m^3
    assert ref205.unloaded_radius == pytest.approx(0.3135)       # .tir UNLOADED_RADIUS
    assert ref205.belt_mass == pytest.approx(7.247)              # .tir BELT_MASS
    assert generic225.unloaded_radius == pytest.approx(0.2286 + 0.6 * 0.225)
    # SPEC (49): a1 + a2 P / P_ref at the nominal pressure
    assert ref205.pressure_factor == pytest.approx(1.0)
    assert ref205.replace(pressure=110e3).pressure_factor == pytest.approx(0.2902 + 0.7098 / 2)
    assert "Table" in ltx.notes["k_st"]


def _write(tmp_path, text):
    src = (load_tire("michelin_ltx_235_85r16").path)
    base = open(src).read()
    p = tmp_path / "t.toml"
    p.write_text(text(base))
    return p


def test_bad_unit_names_file_key_and_allowed(tmp_path):
    p = _write(tmp_path, lambda b: b.replace('k_sr = { value = 1.898e6, unit = "N/m^2"',
                                             'k_sr = { value = 1.898e6, unit = "N/m"'))
    with pytest.raises(InputError) as e:
        load_tire(p)
    msg = str(e.value)
    assert "t.toml" in msg and "stiffness.k_sr" in msg and "N/m^2" in msg


def test_out_of_range_and_even_nelm(tmp_path):
    p = _write(tmp_path, lambda b: b.replace('mu = { value = 0.9', 'mu = { value = -0.2'))
    with pytest.raises(InputError, match="contact.mu|mu"):
        load_tire(p)
    p = _write(tmp_path, lambda b: b.replace("n_elm = 5\n", "n_elm = 4\n"))
    with pytest.raises(InputError, match="odd"):
        load_tire(p)


def test_missing_key_and_bare_number(tmp_path):
    line = 'k_bl = { value = 7.103e6, unit = "N/m^2", source = "Table 17" }\n'
    p = _write(tmp_path, lambda b: b.replace(line, ""))
    with pytest.raises(InputError, match="stiffness.k_bl"):
        load_tire(p)
    line = 'ea = { value = 4.12e6, unit = "N", source = "Table 16" }'
    p = _write(tmp_path, lambda b: b.replace(line, "ea = 4.12e6"))
    with pytest.raises(InputError, match="unit"):
        load_tire(p)


def test_override_with_units_and_validation(ltx):
    q = ltx.replace(pressure="241.3 kPa", k_sr="2e6 N/m^2")
    assert q.pressure == pytest.approx(241.3e3)
    assert q.k_sr == pytest.approx(2e6)
    with pytest.raises(InputError, match="rim radius|rim_radius"):
        ltx.replace(rim_radius=0.5)
    assert math.isclose(ltx.belt_radius, ltx.unloaded_radius - ltx.tread_thickness)
