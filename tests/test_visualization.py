"""Meshcat scene, trail and HTML recording, headless; and the same diagrams without Meshcat."""

from __future__ import annotations

import base64
import pathlib
import re

import numpy as np
import pytest
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from tests.conftest import run_python
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.trajectories import Circle
from tiltrotor_drake.model.vehicle import MakeVehicleSpec
from tiltrotor_drake.systems.meshcat_scene import (
    PREDICTION_PATH,
    REFERENCE_PATH,
    TRAIL_PATH,
    AddMeshcatScene,
    FramingCameraPose,
    HeadingOffset,
    LoadTrail,
    ReferencePathPoints,
    SetReferencePath,
    StartMeshcatIfAvailable,
    TiltrotorGeometry,
)
from tiltrotor_drake.systems.multibody import TiltrotorMultibodyPlant
from tiltrotor_drake.systems.plant import TiltrotorPlant

PLANTS = {"euler_lagrange": TiltrotorPlant, "multibody": TiltrotorMultibodyPlant}


@pytest.fixture(scope="module")
def meshcat() -> Meshcat:
    meshcat = StartMeshcatIfAvailable()
    if meshcat is None:
        pytest.skip("Meshcat cannot start here (e.g. DRAKE_ALLOW_NETWORK=none); the no-viewer tests still run")
    return meshcat


def _commands(html: str) -> list[bytes]:
    """The msgpack commands Meshcat embeds in its static HTML (base64 data URLs)."""
    return [base64.b64decode(blob) for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)]


def fly(plant_name: str, meshcat: Meshcat | None, html_path: pathlib.Path, duration: float = 1.0):
    """Build plant + constant input (+ viewer), simulate ``duration`` s (recording if a viewer), save HTML."""
    eq = hover_equilibrium()
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", PLANTS[plant_name]())
    control = builder.AddSystem(ConstantVectorSource(eq.u + np.array([0.05, 0.0, 0.0, 0.0])))
    builder.Connect(control.get_output_port(), plant.GetInputPort("control"))
    scene = AddMeshcatScene(builder, plant, meshcat, reference_path=Circle(), reference_duration=100.0)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    x0 = eq.state((3.0, 0.0, 1.0))
    x0[13] = 0.3  # a roll rate, so the vehicle visibly moves
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if isinstance(plant, TiltrotorMultibodyPlant):
        plant.SetDissertationState(plant_context, x0)
    else:
        plant.SetState(plant_context, x0)
    if scene is not None:
        scene.StartRecording()
    simulator.AdvanceTo(duration)
    if scene is not None:
        scene.SaveRecording(html_path, context)
    return scene, plant.GetOutputPort("state").Eval(plant_context), x0


@pytest.mark.parametrize("plant_name", sorted(PLANTS))
@pytest.mark.parametrize("viewer", ["meshcat", "disabled"])
def test_recording_is_saved_as_html_or_skipped_without_meshcat(
    plant_name: str, viewer: str, tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch, request
) -> None:
    if viewer == "disabled":
        monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "none")
        meshcat = StartMeshcatIfAvailable()
        assert meshcat is None
    else:
        meshcat = request.getfixturevalue("meshcat")
    html_path = tmp_path / "out" / f"{plant_name}.html"
    scene, x_final, x0 = fly(plant_name, meshcat, html_path)
    assert np.max(np.abs(x_final - x0)) > 0.1  # the simulation ran either way
    if meshcat is None:
        assert scene is None and not html_path.exists()
        return
    html = html_path.read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:200].lower()
    commands = _commands(html)
    animations = [c for c in commands if b"set_animation" in c]
    assert animations, "no animation in the HTML"
    animation = animations[-1]
    for link in ("body", "rotor_r", "rotor_l", "load"):
        assert f"/drake/visualizer/tiltrotor/{link}".encode() in animation
    assert f"{TRAIL_PATH}_recorded/0".encode() in animation and b".visible" in animation
    assert any(REFERENCE_PATH.encode() in c for c in commands)
    msgpack = pytest.importorskip("msgpack")
    tracks = {a["path"]: a["clip"]["tracks"] for a in msgpack.unpackb(animation)["animations"]}
    load_track = {t["name"]: t["keys"] for t in tracks["/drake/visualizer/tiltrotor/load"]}
    assert len(load_track[".position"]) >= 30  # 1 s at 32 frames per second
    first, last = load_track[".position"][0]["value"], load_track[".position"][-1]["value"]
    assert np.linalg.norm(np.subtract(last, first)) > 1e-3  # the load moves in the animation


def test_meshcat_disabled_in_a_fresh_process(tmp_path: pathlib.Path) -> None:
    """End to end with DRAKE_ALLOW_NETWORK=none set before pydrake is imported."""
    html = tmp_path / "never.html"
    repo = pathlib.Path(__file__).parent.parent
    script = (
        "import pathlib, sys\n"
        f"sys.path.insert(0, {str(repo)!r})\n"
        "from tests.test_visualization import fly\n"
        "from tiltrotor_drake.systems.meshcat_scene import StartMeshcatIfAvailable\n"
        "meshcat = StartMeshcatIfAvailable()\n"
        "assert meshcat is None, meshcat\n"
        f"scene, x, x0 = fly('multibody', meshcat, pathlib.Path({str(html)!r}), duration=0.5)\n"
        "assert scene is None and abs(x - x0).max() > 0.01\n"
        "print('ok without viewer')\n"
    )
    result = run_python(script, env={"DRAKE_ALLOW_NETWORK": "none"})
    assert result.returncode == 0, result.stderr
    assert "ok without viewer" in result.stdout
    assert not html.exists()


def test_geometry_frames_follow_the_twin() -> None:
    """Frame poses computed from body_poses equal the MultibodyPlant's own body poses."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(TiltrotorMultibodyPlant())
    scene_graph = builder.AddSystem(SceneGraph())
    geometry = TiltrotorGeometry.AddToBuilder(builder, plant.GetOutputPort("body_poses"), scene_graph, MakeVehicleSpec())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 7), np.zeros(10)])
    plant.SetDissertationState(plant.GetMyMutableContextFromRoot(context), x)
    poses = geometry.get_output_port(0).Eval(geometry.GetMyContextFromRoot(context))
    mbp = plant.get_multibody_plant()
    mbp_context = mbp.GetMyContextFromRoot(context)
    inspector = scene_graph.model_inspector()
    names = set()
    for frame_id in poses.ids():
        name = inspector.GetName(frame_id).split("::")[-1]
        names.add(name)
        expected = mbp.EvalBodyPoseInWorld(mbp_context, mbp.GetBodyByName(name))
        assert poses.value(frame_id).IsNearlyEqualTo(expected, 1e-12), name
    assert names == {"body", "rotor_r", "rotor_l", "load"}
    n_visuals = sum(len(link.visuals) for link in MakeVehicleSpec().links)
    assert len(inspector.GetAllGeometryIds()) == n_visuals


def test_add_meshcat_scene_without_meshcat_adds_nothing() -> None:
    builder = DiagramBuilder()
    plant = builder.AddSystem(TiltrotorPlant())
    assert AddMeshcatScene(builder, plant, None) is None
    assert len(builder.GetSystems()) == 1


def test_reference_path_points_and_errors(meshcat: Meshcat) -> None:
    points = ReferencePathPoints(Circle(), 100.0, count=101)
    assert points.shape == (101, 3)
    np.testing.assert_allclose(points[0], [3.0, 0.0, 1.0], atol=1e-12)  # (5.1-5.2) at t = 0
    np.testing.assert_allclose(points[50], [-3.0, 0.0, 5.0], atol=1e-12)  # half a period
    with pytest.raises(ValueError, match="duration"):
        ReferencePathPoints(Circle(), 0.0)
    with pytest.raises(ValueError, match="reference path"):
        SetReferencePath(meshcat, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="finite"):
        SetReferencePath(meshcat, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="period"):
        LoadTrail(meshcat, period=0.0)


def test_prediction_polyline_draws_the_mpc_horizon(meshcat: Meshcat) -> None:
    """In a closed loop with an MPC the predicted horizon is drawn and follows the controller's output."""
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario
    from tiltrotor_drake.systems.meshcat_scene import PredictionPolyline

    meshcat.Delete(PREDICTION_PATH)
    scenario = scenario_from_dict({"duration": 0.1, "controller": {"kind": "i_ssmpc", "qp_solver": "daqp"}})
    results = run_scenario(scenario, meshcat=meshcat)
    assert results.status == "ok"
    assert meshcat.HasPath(f"{PREDICTION_PATH}/line")
    horizon = scenario.controller.horizon
    assert all(meshcat.HasPath(f"{PREDICTION_PATH}/points/{j}") for j in range(horizon))
    assert not meshcat.HasPath(f"{PREDICTION_PATH}/points/{horizon}")
    with pytest.raises(ValueError, match="horizon"):
        PredictionPolyline(meshcat, 0)


@pytest.mark.parametrize("seed", range(5))
def test_framing_camera_sees_every_point(seed: int) -> None:
    """Every point of the set lies inside the camera's view cone (an independent projection)."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-5, 5, (50, 3)) * rng.uniform(0.1, 2.0, 3)
    fov, aspect = 75.0, 16.0 / 9.0
    camera, target = FramingCameraPose(points, fov_deg=fov, aspect=aspect)
    np.testing.assert_allclose(target, 0.5 * (points.min(0) + points.max(0)))
    axis = (target - camera) / np.linalg.norm(target - camera)
    rays = (points - camera) / np.linalg.norm(points - camera, axis=1)[:, None]
    angles = np.degrees(np.arccos(np.clip(rays @ axis, -1, 1)))
    assert angles.max() < fov / 2  # inside the vertical (the narrower) field of view
    # ... and not absurdly far: the farthest point uses more than a third of the half-angle.
    assert angles.max() > fov / 6


def test_framing_camera_errors() -> None:
    with pytest.raises(ValueError, match="points"):
        FramingCameraPose(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="direction"):
        FramingCameraPose(np.zeros((2, 3)), direction=(0, 0, 0))


def test_heading_offset_ramps_at_its_rate() -> None:
    """yaw = base yaw + a ramp at ``rate`` to the target; the yaw rate is the ramp's slope."""
    base = Circle(yaw=0.2)
    heading = HeadingOffset(base, rate=0.5)
    heading.Retarget(1.0, 0.4)
    for t, offset, rate in [(0.5, 0.0, 0.0), (1.4, 0.2, 0.5), (2.0, 0.4, 0.0), (10.0, 0.4, 0.0)]:
        sample = heading.evaluate(t)
        assert sample.yaw == pytest.approx(0.2 + offset) and sample.yaw_rate == pytest.approx(rate)
        np.testing.assert_array_equal(sample.position, base.evaluate(t).position)
    heading.Retarget(3.0, -0.1)  # back down from 0.4 at the same rate: at 0.1 after 0.6 s
    assert heading.evaluate(3.6).yaw == pytest.approx(0.2 + 0.1) and heading.evaluate(3.6).yaw_rate == -0.5
    assert heading.evaluate(2.0).yaw == pytest.approx(0.6)  # the past is kept
    with pytest.raises(ValueError, match="rate"):
        HeadingOffset(base, rate=0.0)


def test_camera_field_is_checked(meshcat: Meshcat) -> None:
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict

    with pytest.raises(ValueError, match="visualization.camera"):
        scenario_from_dict({"visualization": {"camera": "drone"}})
    assert scenario_from_dict({"visualization": {"camera": "chase"}}).visualization.camera == "chase"
    builder = DiagramBuilder()
    plant = builder.AddSystem(TiltrotorPlant())
    with pytest.raises(ValueError, match="camera"):
        AddMeshcatScene(builder, plant, meshcat, camera="drone")


@pytest.mark.parametrize("camera", ["fixed", "chase"])
def test_camera_target_frames_the_reference_or_follows_the_vehicle(meshcat: Meshcat, camera: str) -> None:
    """The camera target Meshcat keeps (and puts in its HTML) is the box centre, or the vehicle at the end."""
    msgpack = pytest.importorskip("msgpack")
    from tiltrotor_drake.experiments.scenarios import scenario_from_dict
    from tiltrotor_drake.experiments.simulate import run_scenario

    scenario = scenario_from_dict({"duration": 2.0, "controller": {"kind": "lqr"}, "visualization": {"camera": camera},
                                   "trajectory": {"lemniscate": {}}, "initial": {"position": [0, 0, 2]}})
    results = run_scenario(scenario, meshcat=meshcat)
    targets = [msgpack.unpackb(c) for c in _commands(meshcat.StaticHtml()) if b"set_target" in c]
    x, y, z = np.asarray(targets[-1]["value"], dtype=float)  # Meshcat's y-up frame: (x, z, -y)
    target = np.array([x, -z, y])
    if camera == "chase":
        # The main body's centre of mass, a few centimetres from the frame origin (x, y, z).
        np.testing.assert_allclose(target, results.frame[["x", "y", "z"]].iloc[-1], atol=0.1)
    else:
        points = ReferencePathPoints(scenario.trajectory.build(), scenario.duration)
        points = np.vstack([points, [[0, 0, 2]]])
        cable = scenario.plant_params().cable_length
        lo, hi = points.min(0), points.max(0)
        lo[2] -= cable  # the load hangs a cable length below the vehicle
        np.testing.assert_allclose(target, 0.5 * (lo + hi), atol=1e-9)


def test_a_meshcat_started_only_to_record_says_nothing_about_listening():
    """``tiltrotor run --record`` without ``--meshcat`` starts Meshcat to record the run: Drake's "Meshcat listening
    for connections" line would send the user to a viewer that nobody asked for."""
    from tests.conftest import run_python

    code = ("from tiltrotor_drake.systems.meshcat_scene import StartMeshcatIfAvailable\n"
            "import logging; logging.basicConfig(level=logging.INFO)\n"
            "m = StartMeshcatIfAvailable(quiet=QUIET)\nprint('started', m is not None)\n")
    quiet = run_python(code.replace("QUIET", "True"))
    loud = run_python(code.replace("QUIET", "False"))
    if "started False" in quiet.stdout:
        pytest.skip("Meshcat is not available here")
    assert "listening" not in (quiet.stdout + quiet.stderr).lower()
    assert "listening" in (loud.stdout + loud.stderr).lower()
