"""Meshcat in a real browser (headless Chromium) and its controls panel driven like a user would.

The browser tests skip only where chromium/chromedriver are not installed (``.ci/run``
installs them with apt-get when it can); Meshcat tests skip where Meshcat cannot start.
Set ``TILTROTOR_UPDATE_FIGURES=1`` to copy the screenshot to ``docs/figures/``.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import time

import numpy as np
import pytest

from tests.browser_support import Browser, MeshcatUser, missing_browser_parts
from tiltrotor_drake.systems.meshcat_scene import HEADING_SLIDER, PUSH_SLIDERS, StartMeshcatIfAvailable

REPO = pathlib.Path(__file__).resolve().parent.parent
#: A short Chapter 5 run (NI-SSMPC, DAQP) whose recording the browser opens.
OVERRIDES = ["duration=3", "controller.qp_solver=daqp"]


@pytest.fixture(scope="module")
def meshcat():
    meshcat = StartMeshcatIfAvailable()
    if meshcat is None:
        pytest.skip("Meshcat cannot start here (e.g. DRAKE_ALLOW_NETWORK=none)")
    return meshcat


@pytest.fixture(scope="module")
def browser():
    missing = missing_browser_parts()
    if missing is not None:
        pytest.skip(f"{missing}; .ci/run installs them when it can")
    with Browser(1280, 720) as b:
        yield b


@pytest.mark.parametrize("present, expected", [
    ({"chromium", "chromedriver"}, None),
    ({"chromium"}, "chromedriver is not installed here (apt-get install -y chromium-driver)"),
    ({"chromedriver"}, "chromium is not installed here (apt-get install -y chromium)"),
    (set(), "chromium and chromedriver are not installed here (apt-get install -y chromium chromium-driver)"),
])
def test_the_skip_message_names_only_what_is_missing(monkeypatch, present, expected):
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}" if name in present else None)
    assert missing_browser_parts() == expected


def base64_commands(html: str) -> list[bytes]:
    """The msgpack commands Meshcat embeds in its static HTML (base64 data URLs)."""
    import base64
    import re

    return [base64.b64decode(b) for b in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)]


def vehicle_mask(shown: np.ndarray, hidden: np.ndarray, threshold: float = 0.08) -> np.ndarray:
    """Pixels that change when the vehicle's geometry is hidden: where the vehicle is drawn."""
    return np.abs(shown[..., :3] - hidden[..., :3]).max(axis=-1) > threshold


def colour_counts(image: np.ndarray, mask: np.ndarray) -> dict[str, int]:
    """How many masked pixels look like the right rotor (red), the left rotor (green) and the body (blue)."""
    r, g, b = (image[..., i][mask] for i in range(3))
    return {"red": int(np.sum((r > g + 0.2) & (r > b + 0.2))),
            "green": int(np.sum((g > r + 0.15) & (g > b + 0.1))),
            "blue": int(np.sum((b > r + 0.15) & (b > g + 0.1)))}


@pytest.mark.slow
def test_recording_shows_the_vehicle_inside_the_frame(meshcat, browser, tmp_path):
    import matplotlib.image

    from tiltrotor_drake.experiments.scenarios import load_scenario
    from tiltrotor_drake.experiments.simulate import run_scenario

    scenario = load_scenario("ch5_ni_ssmpc_nominal", OVERRIDES)
    html = tmp_path / "meshcat.html"
    results = run_scenario(scenario, meshcat=meshcat, record=html)
    assert results.status == "ok" and html.exists()

    browser.get(html.as_uri())
    browser.wait_for("return typeof viewer !== 'undefined' && viewer.animator && viewer.animator.duration > 0")
    duration = browser.run("return viewer.animator.duration")
    assert duration == pytest.approx(scenario.duration, abs=0.1)
    # Let the animation play to its end (it autoplays once), then look.
    browser.wait_for("return !viewer.animator.playing && viewer.animator.time >= viewer.animator.duration",
                     timeout=duration + 30)
    shot = browser.screenshot(tmp_path / "shown.png")
    browser.run("viewer.scene_tree.find(['drake', 'visualizer']).set_property('visible', false); viewer.set_dirty();")
    time.sleep(0.5)
    hidden = browser.screenshot(tmp_path / "hidden.png")
    shown_px, hidden_px = matplotlib.image.imread(shot), matplotlib.image.imread(hidden)

    mask = vehicle_mask(shown_px, hidden_px)
    height, width = mask.shape
    ys, xs = np.nonzero(mask)
    assert mask.sum() > 300, f"the vehicle covers only {mask.sum()} pixels"
    cx, cy = xs.mean() / width, ys.mean() / height
    assert 0.25 < cx < 0.75 and 0.2 < cy < 0.8, f"vehicle centred at ({cx:.2f}, {cy:.2f}) of the frame"
    assert xs.min() > 0 and xs.max() < width - 1 and ys.min() > 0 and ys.max() < height - 1, "vehicle cut at an edge"
    counts = colour_counts(shown_px, mask)
    assert min(counts.values()) > 20, f"the vehicle's colours are missing: {counts}"
    if os.environ.get("TILTROTOR_UPDATE_FIGURES") == "1":
        shutil.copy(shot, REPO / "docs" / "figures" / "meshcat_recording.png")


def _closed_loop(meshcat, overrides):
    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake.experiments.diagram_config import closed_loop_config
    from tiltrotor_drake.experiments.scenarios import load_scenario
    from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram, SetInitialConditions

    scenario = load_scenario("hover_gust", ["duration=2", "disturbances.gusts=[]", *overrides])
    loop = MakeClosedLoopDiagram(closed_loop_config(scenario), meshcat=meshcat, live_controls=True)
    simulator = Simulator(loop.diagram)
    SetInitialConditions(closed_loop_config(scenario), loop, simulator.get_mutable_context())
    return scenario, simulator, loop


@pytest.mark.slow
def test_sliders_push_the_vehicle_and_turn_the_heading(meshcat):
    """A user moves the y-push and heading sliders (websocket messages, as the controls panel sends)."""
    scenario, simulator, loop = _closed_loop(meshcat, ["controller.qp_solver=daqp"])
    user = MeshcatUser(meshcat.ws_url())
    push, heading = 2.0, 0.4
    name = next(n for n, (i, _, _) in PUSH_SLIDERS.items() if i == 1)
    try:
        user.slider(name, push)
        user.slider(HEADING_SLIDER, heading)
        deadline = time.monotonic() + 5
        while meshcat.GetSliderValue(HEADING_SLIDER) != pytest.approx(heading) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        user.close()
    assert meshcat.GetSliderValue(name) == pytest.approx(push)
    simulator.AdvanceTo(scenario.duration)
    frame = loop.frame(simulator.get_context())
    loop.live_controls.Remove()
    t = frame["time"].to_numpy()

    # The push is the generalized force the plant received (the disturbance columns).
    assert np.allclose(frame["F_y"].iloc[1:], push)
    assert np.allclose(frame[[c for c in frame if c.startswith("F_") and c != "F_y"]].iloc[1:], 0.0)
    # Hovering at equilibrium, a constant push accelerates the vehicle along +y before the
    # controller answers: y(t) - y(0) ≈ F t² / (2 m_total) over the first 0.1 s (within a factor 2).
    p = scenario.nominal_params()
    m_total = p.m1 + p.m2 + p.m3 + p.m4
    early = (t > 0.03) & (t < 0.1)
    dy = frame["y"].to_numpy()[early] - frame["y"].iloc[0]
    free = push * t[early] ** 2 / (2 * m_total)
    assert np.all(dy > 0.5 * free) and np.all(dy < 2.0 * free), (dy, free)
    # The reference heading ramps at HeadingOffset.rate = 0.5 rad/s to the slider's value,
    # and the vehicle follows it.
    assert np.allclose(frame["psi_ref"], np.minimum(0.5 * t, heading), atol=1e-9)
    assert abs(frame["psi"].iloc[-1] - heading) < 0.05


@pytest.mark.slow
@pytest.mark.xfail(strict=False, raises=subprocess.TimeoutExpired,
                   reason="on a fresh clone's two-worker CI run the process has not exited 120 s after Ctrl-C "
                          "(twice); alone, and under load, it exits at once: cause not found yet")
def test_live_run_in_real_time_with_sliders_then_replay_until_ctrl_c(browser, tmp_path):
    """tiltrotor run --meshcat as a user lives it: URL, real time, sliders move the vehicle, replay, Ctrl-C."""
    import re
    import signal
    import subprocess
    import sys

    import matplotlib.image

    from tiltrotor_drake.systems.meshcat_scene import REPLAY_BUTTON

    if os.environ.get("DRAKE_ALLOW_NETWORK") == "none":
        pytest.skip("Meshcat is disabled (DRAKE_ALLOW_NETWORK=none)")
    duration = 8.0
    command = [sys.executable, "-m", "tiltrotor_drake.cli", "run", "ch5_ni_ssmpc_nominal", "--meshcat", "--no-progress",
               "--set", f"duration={duration}", "--set", "disturbances.steps=[]", "--set", "controller.qp_solver=daqp"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # The same run once without Meshcat, untimed: on a fresh clone it compiles the kernels (minutes), which the
    # timed steps below (real-time pacing, the exit on Ctrl-C) must not wait for.
    warm = [a for a in command if a != "--meshcat"] + ["--set", "duration=0.2"]
    subprocess.run(warm, cwd=tmp_path, capture_output=True, text=True, env=env, timeout=1800, check=True)
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []

    def wait_for_line(pattern: str, timeout: float) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line and process.poll() is not None:
                break
            lines.append(line)
            match = re.search(pattern, line)
            if match:
                return match
        raise AssertionError(f"no line matching {pattern!r} in:\n{''.join(lines)}")

    try:
        url = wait_for_line(r"Meshcat: open (http://\S+)", 120).group(1)
        browser.get(url)
        browser.wait_for(f"return typeof viewer !== 'undefined' && viewer.gui_controllers && "
                         f"Object.keys(viewer.gui_controllers).length >= {len(PUSH_SLIDERS) + 1}", timeout=120)
        user = MeshcatUser(url.replace("http://", "ws://"))
        user.slider("push y [N]", 2.5)
        user.slider(HEADING_SLIDER, 0.4)
        browser.run("viewer.gui.open();")
        time.sleep(3.0)
        shot = browser.screenshot(tmp_path / "live.png")
        summary = wait_for_line(r"ok; ([\d.]+) s simulated in ([\d.]+) s", duration + 120)
        simulated, wall = float(summary.group(1)), float(summary.group(2))
        assert simulated == pytest.approx(duration)
        assert wall > 0.9 * simulated, f"not paced in real time: {simulated} s in {wall} s"
        wait_for_line(r"Meshcat stays open at .*Ctrl-C", 30)
        time.sleep(1.0)
        assert process.poll() is None, "the viewer did not stay open"
        assert browser.run("return !viewer.animator || viewer.animator.duration == 0"), "replayed before asked"
        user.click(REPLAY_BUTTON)
        browser.wait_for("return viewer.animator && viewer.animator.duration > 0", timeout=30)
        assert browser.run("return viewer.animator.duration") == pytest.approx(duration, abs=0.1)
        user.close()
        browser.get("about:blank")  # the tab closed first: its socket does not hold the server's shutdown
        process.send_signal(signal.SIGINT)
        assert process.wait(120) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(10)
    image = matplotlib.image.imread(shot)
    assert image.shape[0] > 100 and image.std() > 0.01  # a rendered scene, not a blank page
    if os.environ.get("TILTROTOR_UPDATE_FIGURES") == "1":
        shutil.copy(shot, REPO / "docs" / "figures" / "meshcat_live_sliders.png")


@pytest.mark.slow
def test_pause_and_record_buttons(meshcat, browser, tmp_path, capsys):
    """Pause holds the simulation (real-time pacing resumes without catching up); record saves HTML."""
    import threading

    from tiltrotor_drake.experiments.scenarios import load_scenario
    from tiltrotor_drake.experiments.simulate import run_scenario
    from tiltrotor_drake.systems.meshcat_scene import PAUSE_BUTTON, RECORD_BUTTON

    scenario = load_scenario("hover_gust", ["duration=6", "controller.qp_solver=daqp"])  # room for a slow browser
    pause = 1.5
    log: list[str] = []
    url, ws_url = meshcat.web_url(), meshcat.ws_url()  # Meshcat's methods belong to the main thread

    # The viewer is loaded and connected before the run starts: the paced run lasts only `duration`, and a
    # browser that is still starting when the run adds its buttons would click after the run had ended.
    browser.get(url)
    browser.wait_for("return typeof viewer !== 'undefined' && viewer.connection && "
                     "viewer.connection.readyState === WebSocket.OPEN", timeout=120)

    def user_clicks():
        browser.wait_for(f"return viewer.gui_controllers && {PAUSE_BUTTON!r} in viewer.gui_controllers", timeout=60)
        user = MeshcatUser(ws_url)
        time.sleep(0.5)
        user.click(PAUSE_BUTTON)
        time.sleep(pause)
        user.click(PAUSE_BUTTON)
        time.sleep(0.3)
        user.click(RECORD_BUTTON)
        time.sleep(0.5)  # let the server read the click before the socket closes
        user.close()
        log.append("done")

    thread = threading.Thread(target=user_clicks, daemon=True)
    thread.start()
    results = run_scenario(scenario, meshcat=meshcat, realtime_rate=1.0, live_controls=True)
    thread.join(30)
    assert log == ["done"] and results.status == "ok"
    assert "paused at t = " in capsys.readouterr().err
    # Held for the pause, and no catching up after it (pacing restarts): a slow machine can only add to this.
    assert results.wall_time > scenario.duration + 0.8 * pause, "the pause did not hold the simulation"
    saved = results.extras["saved_recordings"]
    assert len(saved) == 1 and saved[0].exists()
    assert "set_animation" in str(base64_commands(saved[0].read_text(encoding="utf-8")))
    assert PAUSE_BUTTON not in meshcat.GetButtonNames()  # the run removes its controls
