"""The rig's compiled Magic Formula loop against the general Python coupling path.

Independent reference: the Python path (``TireCoupling`` + ``MagicFormulaTire.step`` + the rig's
Python controllers and logging). The compiled loop (:mod:`hsstm_mj.rigs.mf_rig_fast`) uses the
vehicle's compiled tyre (``vehicle.tires_numba.mf_wheel``), which equals ``MagicFormulaTire`` to
round-off (``tests/vehicle/test_tires_numba.py``: the same formulas, sums in another order). Over
whole passes with the rig's feedback (servo, PID, load control) the channels must agree to 1e-10
of each channel's largest value (measured: 1.2e-14 / 1.5e-14 on the slip and cornering sweeps;
the bound leaves room for other compilers' round-off, and a formula difference shows at 1e-4 or
more), the NaN pattern of the extra channels (absent while airborne) must be the same, and every
metric must agree to 1e-9 relative.
"""
import numpy as np
import pytest

from hsstm_mj.rigs import mf_rig_fast, single_wheel_fast
from hsstm_mj.run import prepare

SWEEP = ["series.loads_n=[4000.0]", "passes.distance_m=2.0", "scenario.plots=false"]
CASES = {
    "slip_sweep_servo": ("flat_track_mf_slip", SWEEP),
    "angle_sweep": ("flat_track_mf_cornering", SWEEP),
    "chirp_pid_active_load": ("flat_track_mf_chirp", [   # the chirp needs two frequency segments
        "rig.speed_m_per_s=1.0", "passes.distance_m=7.2", "scenario.plots=false",
        "slip.control=\"pid\"",
        "slip.value=0.05", "rig.load_mode=\"active\""]),
}


def _case(name, sets):
    sc = prepare(name, sets)
    return sc.cases[0][1] if hasattr(sc, "cases") else sc


def _close(fast, slow, what):
    if isinstance(slow, float) and slow != slow:
        assert fast != fast, what
    elif isinstance(slow, float):
        assert fast == pytest.approx(slow, rel=1e-9, abs=1e-12), what
    else:
        assert fast == slow, what


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_loop_equals_python_path_to_round_off(case, monkeypatch):
    monkeypatch.setattr(single_wheel_fast, "CHUNK_STEPS", 997)
    name, sets = CASES[case]
    monkeypatch.setattr(mf_rig_fast, "ENABLED", True)
    sc_f = _case(name, sets)
    assert mf_rig_fast.eligible(sc_f, sc_f.make_tire())
    fast = sc_f._run_pass(0)
    monkeypatch.setattr(mf_rig_fast, "ENABLED", False)
    slow = _case(name, sets)._run_pass(0)
    assert set(fast.channels) == set(slow.channels)
    for ch, series in slow.channels.items():
        a, b = fast.channels[ch].values, series.values
        assert np.array_equal(np.isnan(a), np.isnan(b)), ch
        ok = ~np.isnan(b)
        scale = max(float(np.max(np.abs(b[ok]))) if ok.any() else 0.0, 1e-30)
        assert float(np.max(np.abs(a[ok] - b[ok]), initial=0.0)) <= 1e-10 * scale, ch
    assert fast.metrics.keys() == slow.metrics.keys()
    for key, v in slow.metrics.items():
        _close(fast.metrics[key], v, key)
    assert abs(slow.metrics["sim_time_s"] - fast.metrics["sim_time_s"]) == 0.0


def test_eligibility(monkeypatch):
    """Flat rigid ground only (a road or a deformable grid keeps the Python path), no observers,
    the limits modes the compiled tyre has."""
    monkeypatch.setattr(mf_rig_fast, "ENABLED", True)
    sc = _case("flat_track_mf_slip", SWEEP)
    tire = sc.make_tire()
    assert mf_rig_fast.eligible(sc, tire)
    sc.observers.append(lambda model, data: None)
    assert not mf_rig_fast.eligible(sc, tire)
    sc.observers.clear()
    tire.limits = "raise"
    assert not mf_rig_fast.eligible(sc, tire)
    cleat = _case("flat_track_mf_slip", SWEEP + ['road.kind="cleat"', "road.height_m=0.02",
                                                 "road.length_m=0.1", "road.x_m=1.0"])
    assert not mf_rig_fast.eligible(cleat, cleat.make_tire())
