"""The terrain: YAML round trip, bad input, footholds, and the simulated stones equal to the
controller's (one object makes both)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.geometry import Box, HalfSpace
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from shapely.geometry import Point, Polygon

from m2v2.experiments.scenario import ScenarioError, dump_scenario, load_scenario
from m2v2.robot.plant import add_plant
from m2v2.terrain import (
    FlatGround,
    SteppingStones,
    Stone,
    StoneGenerator,
    foothold,
    sole_about_reference,
    sole_overhang,
    stone_tops,
)

STONES = "terrain: !SteppingStones {stones: [{center: [0.4, -0.1], size: [0.3, 0.25], yaw: 0.1}], floor_depth: 0.4}"
GENERATED = "terrain: !SteppingStones {generator: {seed: 4, groups: 2, gap: [0.05, 0.1]}}"


def test_flat_ground_is_the_default_and_stones_round_trip():
    assert isinstance(load_scenario().terrain, FlatGround)
    for text in (STONES, GENERATED):
        s = load_scenario(data=text)
        again = load_scenario(data=dump_scenario(s))
        assert again.terrain == s.terrain
        wkt = lambda t: [p.polygon().wkt for p in t.all_stones()]  # noqa: E731
        assert wkt(again.terrain) == wkt(s.terrain)
    explicit = load_scenario(data=STONES).terrain
    assert explicit.stones[0].center == [0.4, -0.1] and explicit.floor_depth == 0.4


@pytest.mark.parametrize("text, message", [
    ("terrain: !SteppingStones {stones: [{size: [0.3, -0.2]}]}", "terrain.stones[0].size[1]: expected a number > 0"),
    ("terrain: !SteppingStones {stones: [{}], floor_depth: 0.2}", "terrain.floor_depth: expected a number >= 0.3"),
    ("terrain: !SteppingStones {}", "terrain: expected stones or a generator"),
    ("terrain: !SteppingStones {generator: {gap: [0.2, 0.1]}}", "terrain.generator.gap: expected [low, high]"),
    ("terrain: !SteppingStones {generator: {groups: 0}}", "terrain.generator.groups: expected an integer >= 1"),
    ("terrain: !SteppingStones {generator: {first_side: up}}", "terrain.generator.first_side: expected one of"),
    ("terrain: !Stones {}", "terrain"),
    ("terrain: !SteppingStones {stones: [{centre: [0, 0]}]}", "terrain"),
])
def test_bad_terrain_is_one_line_naming_the_culprit(text, message):
    with pytest.raises(ScenarioError) as e:
        load_scenario(data=text)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_generator_makes_groups_of_three_with_gaps_and_offsets_in_range():
    g = StoneGenerator(seed=7, groups=4, gap=[0.02, 0.06], group_gap=[0.1, 0.12], lateral_offset=[-0.05, 0.05],
                       yaw=[0.0, 0.0])
    stones = g.stones()
    assert len(stones) == 2 + 12                               # start pad, 4 x 3, end pad
    course = stones[1:-1]
    gaps = [b.center[0] - 0.5 * b.size[0] - (a.center[0] + 0.5 * a.size[0]) for a, b in zip(course, course[1:])]
    for i, gap in enumerate(gaps):
        lo, hi = (0.1, 0.12) if (i + 1) % 3 == 0 else (0.02, 0.06)
        assert lo - 1e-9 <= gap <= hi + 1e-9
    sides = [np.sign(s.center[1]) for s in course]
    assert sides == [-1, 1] * 6                                # right foot first, alternating
    assert all(abs(abs(s.center[1]) - 0.1) <= 0.05 + 1e-9 for s in course)
    assert StoneGenerator(seed=7, groups=4).stones() == StoneGenerator(seed=7, groups=4).stones()
    assert StoneGenerator(seed=8, groups=4).stones() != StoneGenerator(seed=7, groups=4).stones()


def _sole(reference, yaw):
    return Polygon(sole_about_reference(yaw) + np.asarray(reference))


@given(cx=st.floats(-1, 1), cy=st.floats(-1, 1), length=st.floats(0.23, 0.5), width=st.floats(0.12, 0.4),
       yaw=st.floats(-0.5, 0.5), foot_yaw=st.floats(-0.3, 0.3), u=st.floats(0, 1), v=st.floats(0, 1))
def test_foothold_is_where_the_whole_sole_fits_on_the_stone(cx, cy, length, width, yaw, foot_yaw, u, v):
    top = Stone([cx, cy], [length, width], yaw).polygon()
    hold = foothold(top, foot_yaw)
    if hold.is_empty:
        return
    # A point of the foothold (by its bounds, kept if inside): the sole there is on the stone.
    x0, y0, x1, y1 = hold.bounds
    p = Point(x0 + u * (x1 - x0), y0 + v * (y1 - y0))
    sole = _sole(p.coords[0], foot_yaw)
    if hold.covers(p):
        assert sole_overhang(sole, [top]) < 1e-6
    elif hold.exterior.distance(p) > 1e-6:
        assert not top.buffer(1e-9).covers(sole)


def test_stone_margin_keeps_the_sole_that_far_inside():
    top = Stone([0, 0], [0.3, 0.2]).polygon()
    loose, tight = foothold(top, 0.0), foothold(top, 0.0, margin=0.02)
    # The reference point is the sole's centroid: 0.3 - 0.22 long, 0.2 - 0.11 wide.
    assert loose.bounds == pytest.approx((-0.04, -0.045, 0.04, 0.045))
    assert tight.bounds == pytest.approx((loose.bounds[0] + 0.02, -0.025, loose.bounds[2] - 0.02, 0.025))


def _world_geometry(terrain):
    builder = DiagramBuilder()
    handles = add_plant(builder, MultibodyPlantConfig(time_step=0.001), terrain=terrain)
    inspector = handles.scene_graph.model_inspector()
    world = handles.plant.GetBodyFrameIdOrThrow(handles.plant.world_body().index())
    shapes = []
    for g in inspector.GetGeometries(world, None):
        shape = inspector.GetShape(g)
        X = inspector.GetPoseInFrame(g)
        shapes.append((inspector.GetName(g), shape, X, inspector.GetProximityProperties(g) is not None))
    return shapes


def test_the_simulated_stones_are_the_controllers_stones():
    terrain = SteppingStones(generator=StoneGenerator(seed=2, groups=2), floor_depth=0.6)
    tops = stone_tops(terrain)
    collision = [(n, s, X) for n, s, X, c in _world_geometry(terrain) if c]
    boxes = [(s, X) for n, s, X in collision if isinstance(s, Box)]
    floors = [X for n, s, X in collision if isinstance(s, HalfSpace)]
    assert len(boxes) == len(tops) and len(floors) == 1
    assert floors[0].translation()[2] == pytest.approx(-0.6)
    for (box, X), top in zip(boxes, tops):
        # The box's top face, from the SceneGraph's shape and pose, is the controller's polygon.
        hx, hy, hz = box.width() / 2, box.depth() / 2, box.height() / 2
        corners = [X.multiply(np.array([sx * hx, sy * hy, hz])) for sx, sy in ((1, -1), (1, 1), (-1, 1), (-1, -1))]
        assert all(c[2] == pytest.approx(0.0, abs=1e-12) for c in corners)
        face = Polygon([c[:2] for c in corners])
        assert face.symmetric_difference(top).area < 1e-12
        assert X.translation()[2] - hz == pytest.approx(-0.6)   # down to the floor


def test_flat_ground_is_one_half_space_at_zero():
    collision = [(s, X) for n, s, X, c in _world_geometry(FlatGround()) if c]
    assert len(collision) == 1 and isinstance(collision[0][0], HalfSpace)
    assert collision[0][1].translation() == pytest.approx(np.zeros(3))
    assert not stone_tops(FlatGround())
    assert math.isnan(sole_overhang(Polygon(), []))
