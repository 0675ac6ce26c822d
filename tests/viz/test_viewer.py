"""The live viewer under a virtual X display (Debian's Xvfb, started here): it opens, advances the
scenario, obeys pause / single step / reset, and closes cleanly; without a display it says what to
install.

The reference is the step count: every step of the scenario's own loop passes through the viewer's
observer, so pausing must stop the count, each single-step request must add exactly one step, and a
reset must start a new run from t = 0.
"""
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Debian's xvfb package")

SCENARIO = "bevameter_loose_sand"


@pytest.fixture(scope="module")
def display():
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x1024x24",
                             "-nolisten", "tcp"], pass_fds=(w,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as fh:
        number = fh.readline().strip()  # written once the server accepts clients
    assert number, "Xvfb did not report its display"
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def _env(display):
    env = dict(os.environ, DISPLAY=display)
    env.pop("WAYLAND_DISPLAY", None)
    return env


def test_viewer_opens_advances_and_closes(display):
    proc = subprocess.run([sys.executable, "-m", "hsstm_mj.viz.viewer", SCENARIO, "--max-steps", "400",
                           "--speed", "0", "--overlay"], env=_env(display), capture_output=True,
                          text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert "max steps (400) reached after 400 steps in 1 run(s)" in proc.stdout
    assert "Traceback" not in proc.stderr


KEYS_SCRIPT = textwrap.dedent("""
    import json, sys, threading, time
    from hsstm_mj.viz import viewer as V

    log = {}
    opts = V.ViewerOptions(speed=0, max_steps=None, exit_at_end=True, display_hz=30)
    lv = V.LiveViewer(opts)
    from hsstm_mj.run import prepare

    def driver():
        while lv.handle is None or lv.total_steps < 1200:  # t = 0.6 s
            time.sleep(0.01)
        lv.key_callback(V.KEY_SPACE)               # pause
        time.sleep(0.5)
        n0 = lv.total_steps
        time.sleep(1.0)
        log["paused_advance"] = lv.total_steps - n0
        for _ in range(3):
            lv.key_callback(V.KEY_RIGHT)           # three single steps
            time.sleep(0.5)
        log["stepped"] = lv.total_steps - n0
        log["time_before_reset"] = float(lv.display_data.time)
        lv.key_callback(V.KEY_BACKSPACE)           # reset while paused: a new run starts, paused
        while lv.runs < 2:
            time.sleep(0.001)
        shown = lv.syncs
        while lv.syncs < shown + 2:                # the window has shown the new run
            time.sleep(0.001)
        log["time_after_reset"] = float(lv.display_data.time)
        log["steps_after_reset"] = lv.steps
        log["runs"] = lv.runs
        lv.key_callback(V.KEY_SPACE)               # and runs on
        deadline = time.monotonic() + 60.0
        while lv.steps < 100 and time.monotonic() < deadline:
            time.sleep(0.001)
        log["steps_after_resume"] = lv.steps
        lv.handle.close()                          # the user closes the window

    threading.Thread(target=driver, daemon=True).start()
    reason = None
    try:
        while True:
            sc = prepare(sys.argv[1], ["scenario.duration_s=20"])
            lv.attach(sc)
            try:
                sc.run(__import__("pathlib").Path(sys.argv[2]))
            except V.ResetRequested:
                continue
            except V.ViewerClosed as exc:
                reason = str(exc)
            break
    finally:
        lv.close()
    log["reason"] = reason
    print(json.dumps(log))
""")


def test_viewer_keys_pause_step_and_reset(display, tmp_path):
    script = tmp_path / "keys.py"
    script.write_text(KEYS_SCRIPT)
    proc = subprocess.run([sys.executable, str(script), SCENARIO, str(tmp_path)], env=_env(display),
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    import json

    log = json.loads(proc.stdout.strip().splitlines()[-1])
    assert log["paused_advance"] == 0
    assert log["stepped"] == 3
    # the reset came while paused, so the new run waits at its first step (t = one 1 ms step), on any
    # machine load; before, the comparison was with a resumed run's time a few frames in, which a fast
    # machine pushed past the time reached before the reset
    assert log["time_before_reset"] > 0.6
    assert log["runs"] == 2 and log["steps_after_reset"] == 1
    assert log["time_after_reset"] == pytest.approx(0.001, abs=1e-9)
    assert log["steps_after_resume"] >= 100
    assert log["reason"] == "window closed"


def test_viewer_without_display_says_what_to_install():
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    proc = subprocess.run([sys.executable, "-m", "hsstm_mj.viz.viewer", SCENARIO, "--max-steps", "5"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 4
    assert "DISPLAY is not set" in proc.stderr and "xvfb" in proc.stderr
