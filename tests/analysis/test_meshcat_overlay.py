"""The Meshcat overlays: their numerics, the LeafSystem on fixed inputs, and a recorded
closed-loop run whose replay.html holds every overlay, animated."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from shapely.geometry import Polygon

from m2v2.analysis.meshcat_overlay import (
    ROOT,
    MeshcatOverlay,
    OverlayParams,
    arrow_pose,
    region_pieces,
    replay_contents,
    triangulate,
)
from m2v2.capturability.capture_region import vertices_vector
from m2v2.control.support_geometry import controller_plant
from m2v2.model import Posture, standing_state

from conftest import DIAGRAMS, push


def _area(vertices, faces):
    a, b, c = (vertices[:2, faces[i]] for i in range(3))
    return 0.5 * np.abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).sum()


def test_region_record_reads_back_every_piece():
    square = Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    other = Polygon([(2, 0), (3, 0), (2.5, 1)])
    pieces = region_pieces(vertices_vector(square.union(other), 96))
    assert sorted(len(p) for p in pieces) == [3, 4]
    assert region_pieces(vertices_vector(Polygon(), 96)) == []


def test_a_non_convex_region_is_filled_exactly_not_by_its_hull():
    ell = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], dtype=float)   # area 3, hull 3.5
    vertices, faces = triangulate([ell], z=0.01)
    assert _area(vertices, faces) == pytest.approx(3.0)
    assert np.all(vertices[2] == 0.01)


def test_arrow_pose_points_along_the_push():
    X = arrow_pose(np.array([0.0, 0.0, 1.0]), np.array([0.0, -3.0, 0.0]))
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], [0, -1, 0], atol=1e-12)   # +z along the push
    np.testing.assert_allclose(X.translation(), [0, 0, 1])
    down = arrow_pose(np.zeros(3), np.array([0.0, 0.0, -2.0]))
    np.testing.assert_allclose(down.rotation().matrix()[:, 2], [0, 0, -1], atol=1e-12)


def test_params_are_checked():
    with pytest.raises(ValueError, match="visualization.rate"):
        OverlayParams(rate=0.0).validate()
    with pytest.raises(ValueError, match="visualization.enabled"):
        OverlayParams(enabled="yes").validate()


def test_ports_and_a_recording_on_fixed_inputs():
    """Two publishes with different capture regions while recording: two pooled region
    meshes, shown one after the other; the push arrow and points are animated."""
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    plant = controller_plant()
    overlay = MeshcatOverlay(meshcat, plant, OverlayParams(rate=10.0))
    names = {overlay.get_input_port(i).get_name(): overlay.get_input_port(i).size()
             for i in range(overlay.num_input_ports())}
    assert names == {"estimated_state": plant.num_multibody_states(), "com": 3, "icp": 2, "desired_cop": 2,
                     "measured_cop": 2, "capture_region_vertices": 193, "legs_in_stance": 2,
                     "step_target": 3, "push_force": 3}
    context = overlay.CreateDefaultContext()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture())
    overlay.GetInputPort("estimated_state").FixValue(context, x0)
    overlay.GetInputPort("icp").FixValue(context, [0.05, 0.0])
    overlay.GetInputPort("legs_in_stance").FixValue(context, [1.0, 1.0])
    overlay.GetInputPort("push_force").FixValue(context, [100.0, 0.0, 0.0])
    # com, CoPs and step target unconnected: not drawn, no error.
    meshcat.StartRecording(set_visualizations_while_recording=False)
    overlay.set_recording(True)
    for t, r in ((0.0, 0.1), (0.1, 0.2)):
        context.SetTime(t)
        disk = Polygon(np.c_[r * np.cos(np.linspace(0, 6, 12)), r * np.sin(np.linspace(0, 6, 12))])
        overlay.GetInputPort("capture_region_vertices").FixValue(context, vertices_vector(disk, 96))
        overlay.ForcedPublish(context)
    assert overlay.pool_sizes["capture_region"] == 2
    assert overlay.pool_sizes["support_polygon"] == 1   # the feet did not move
    meshcat.StopRecording()
    meshcat.PublishRecording()
    objects, animated = replay_contents(meshcat.StaticHtml())
    for i in (0, 1):
        assert f"{ROOT}/capture_region/{i}" in objects
        assert ".visible" in animated[f"{ROOT}/capture_region/{i}"]
    assert {".position", ".visible"} <= animated[f"{ROOT}/icp"]
    assert {".position", ".quaternion", ".visible"} <= animated[f"{ROOT}/push"]
    assert f"{ROOT}/com" in objects and ".position" not in animated.get(f"{ROOT}/com", set())


def test_the_recorded_push_recovery_replay_holds_every_overlay(tmp_path):
    """Standing, a 25 N s forward push at 0.5 s: one recovery step. Its replay.html has every
    overlay of the issue, each animated over the run."""
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data=["duration: 2.0", push(0.5, 25.0, (1.0, 0.0))])
    result = run_scenario(scenario, out_dir=tmp_path, meshcat_html=True, plots=False)
    assert result.stood and result.steps_taken == 1
    objects, animated = replay_contents((tmp_path / "replay.html").read_text())
    for name in ("icp", "desired_cop", "measured_cop", "com", "step_target", "push"):
        assert ".visible" in animated[f"{ROOT}/{name}"], name
    for name in ("icp", "desired_cop", "measured_cop", "com", "step_target", "push"):
        assert {".position", ".quaternion"} <= animated[f"{ROOT}/{name}"], name
    for pool in ("capture_region", "support_polygon", "footprints"):
        meshes = [p for p in objects if p.startswith(f"{ROOT}/{pool}/")]
        assert meshes, pool
        assert all(".visible" in animated[p] for p in meshes), pool
    # Single support shrinks the support polygon to one sole and the capture region changes
    # with the ICP: both are redrawn during the run, not once.
    assert sum(p.startswith(f"{ROOT}/capture_region/") for p in objects) > 3
    assert sum(p.startswith(f"{ROOT}/support_polygon/") for p in objects) > 1
    assert sum(p.startswith(f"{ROOT}/footprints/") for p in objects) == 1   # the one step
