"""The terrain the robot walks on (Sec. 5.2, Fig. 21): flat ground, or stepping stones over a pit.

One terrain object gives both halves of the world: the simulated robot's SceneGraph collision
and visual geometry (`register_terrain`, used by m2v2.robot.plant) and what the controller is
told about it (`stone_tops`, `footholds`: the allowable CoP regions of the step's contact
reference point), so the two can never disagree. The scenario chooses it by YAML tag:

    terrain: !FlatGround {}                                   # the default
    terrain: !SteppingStones {stones: [{center: [0.4, -0.1], size: [0.3, 0.2]}, ...]}
    terrain: !SteppingStones {generator: {seed: 3, groups: 7, gap: [0.0, 0.15]}}

Stone tops are at z = 0 (what the flat-ground controller's touchdown detection and the
estimator's feet-on-ground assume), standing on a floor `floor_depth` >= 0.3 m below them:
a missed stone is a fall, not a step onto flat ground.

Numerics (polygons, the generator) are plain functions; only register_terrain touches Drake.
"""

import math
import typing
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.affinity import translate
from shapely.geometry import Polygon

from m2v2 import params as check
from m2v2.model import Side, contact_reference_point_in_foot, sole_polygon_in_foot

#: The shallowest pit the stones may stand over [m] (the issue: 0.3 m or more below the tops).
MIN_FLOOR_DEPTH = 0.3


@dataclass
class Stone:
    """One stepping stone: a box whose top face is at z = 0. center: the top's centre x, y [m],
    world; size: length along the stone's own x and width along its y [m]; yaw [rad] about z."""

    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    size: list[float] = field(default_factory=lambda: [0.3, 0.2])
    yaw: float = 0.0

    def validate(self, where: str) -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.vector(where, "center", self.center, 2)
        check.vector(where, "size", self.size, 2, lo=0.0, lo_open=True)
        check.number(where, "yaw", self.yaw, lo=-math.pi, hi=math.pi)

    def polygon(self) -> Polygon:
        """The top face as a counter-clockwise world x-y polygon [m]."""
        return _rectangle(self.center, self.size, self.yaw)


def _rectangle(center, size, yaw: float) -> Polygon:
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    return Polygon(local @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=float))


def _range(where: str, name: str, values, lo: float | None = None) -> None:
    check.vector(where, name, values, 2, lo=lo)
    if values[0] > values[1]:
        raise ValueError(f"{where}.{name}: expected [low, high] with low <= high, got {list(values)}")


@dataclass
class StoneGenerator:
    """A seeded random course (the paper's Fig. 21: stones clustered in groups of three).

    From a start pad under the standing robot (x from -start_pad[0] + start_pad_front to
    start_pad_front [m], start_pad[1] wide), `groups` groups of three stones follow along +x,
    alternating sides beginning with `first_side` (the first swing leg's), each stone centred
    step_width / 2 [m] to its side plus a lateral offset drawn from `lateral_offset` [m], its
    length along x from `stone_length`, its width from `stone_width`, its yaw from `yaw`
    [rad]. Between consecutive stones of a group the free gap along x is drawn from `gap`
    [m], between groups from `group_gap`; after the last stone, a gap and an end pad of size
    `end_pad` [m] to stop on. Each range is [low, high], drawn uniformly with numpy's
    default_rng(seed).
    """

    seed: int = 0
    groups: int = 7
    first_side: str = "right"
    step_width: float = 0.20
    stone_length: list[float] = field(default_factory=lambda: [0.28, 0.32])
    stone_width: list[float] = field(default_factory=lambda: [0.22, 0.28])
    gap: list[float] = field(default_factory=lambda: [0.0, 0.06])
    group_gap: list[float] = field(default_factory=lambda: [0.03, 0.08])
    lateral_offset: list[float] = field(default_factory=lambda: [-0.05, 0.05])
    yaw: list[float] = field(default_factory=lambda: [-0.1, 0.1])
    start_pad_front: float = 0.20
    start_pad: list[float] = field(default_factory=lambda: [0.6, 0.6])
    end_pad: list[float] = field(default_factory=lambda: [2.0, 0.6])

    def validate(self, where: str) -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.integer(where, "seed", self.seed, lo=0)
        if self.seed > 2**32 - 1:
            raise ValueError(f"{where}.seed: expected an integer < 2^32, got {self.seed}")
        check.integer(where, "groups", self.groups, lo=1)
        if self.groups > 1000:
            raise ValueError(f"{where}.groups: expected at most 1000 groups, got {self.groups}")
        check.choice(where, "first_side", self.first_side, ("left", "right"))
        check.nonnegative(where, "step_width", self.step_width)
        _range(where, "stone_length", self.stone_length, lo=0.01)
        _range(where, "stone_width", self.stone_width, lo=0.01)
        _range(where, "gap", self.gap, lo=0.0)
        _range(where, "group_gap", self.group_gap, lo=0.0)
        _range(where, "lateral_offset", self.lateral_offset)
        _range(where, "yaw", self.yaw)
        if max(abs(v) for v in self.yaw) > math.pi / 4:
            raise ValueError(f"{where}.yaw: expected yaws within +-pi/4, got {list(self.yaw)}")
        check.number(where, "start_pad_front", self.start_pad_front)
        check.vector(where, "start_pad", self.start_pad, 2, lo=0.0, lo_open=True)
        check.vector(where, "end_pad", self.end_pad, 2, lo=0.0, lo_open=True)

    def stones(self) -> list[Stone]:
        """The course: start pad, 3 x groups stones, end pad (in walking order)."""
        rng = np.random.default_rng(self.seed)
        u = lambda r: float(rng.uniform(r[0], r[1]))  # noqa: E731
        out = [Stone([self.start_pad_front - 0.5 * self.start_pad[0], 0.0], list(self.start_pad), 0.0)]
        x, side = self.start_pad_front, Side.from_name(self.first_side)
        for g in range(self.groups):
            for i in range(3):
                gap = u(self.group_gap if (i == 0 and g > 0) else self.gap)
                length, width, offset, yaw = (u(self.stone_length), u(self.stone_width),
                                              u(self.lateral_offset), u(self.yaw))
                # A yawed stone's extent along x is longer than its length: keep the gap free.
                reach = 0.5 * (length * abs(math.cos(yaw)) + width * abs(math.sin(yaw)))
                cx = x + gap + reach
                out.append(Stone([cx, side.sign * 0.5 * self.step_width + offset], [length, width], yaw))
                x, side = cx + reach, side.other
        gap = u(self.gap)
        out.append(Stone([x + gap + 0.5 * self.end_pad[0], 0.0], list(self.end_pad), 0.0))
        return out


@dataclass
class FlatGround:
    """Flat, unbounded ground at z = 0 (the default terrain)."""

    def validate(self, where: str = "terrain") -> None:
        """Nothing to check."""

    def all_stones(self) -> list[Stone]:
        """No stones: the ground is everywhere."""
        return []


@dataclass
class SteppingStones:
    """Stepping stones over a pit (Sec. 5.2): the explicit `stones`, then those of `generator`
    (if given), their tops at z = 0, on a floor `floor_depth` [m] below (>= 0.3)."""

    stones: list[Stone] = field(default_factory=list)
    generator: StoneGenerator | None = None
    floor_depth: float = 0.5

    def validate(self, where: str = "terrain") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for i, s in enumerate(self.stones):
            s.validate(f"{where}.stones[{i}]")
        if self.generator is not None:
            self.generator.validate(f"{where}.generator")
        elif not self.stones:
            raise ValueError(f"{where}: expected stones or a generator, got neither")
        check.number(where, "floor_depth", self.floor_depth, lo=MIN_FLOOR_DEPTH)

    def all_stones(self) -> list[Stone]:
        """The explicit stones, then the generated ones."""
        return list(self.stones) + (self.generator.stones() if self.generator is not None else [])


#: The scenario's `terrain` field: one of these, chosen by YAML tag.
Terrain = typing.Union[FlatGround, SteppingStones]  # noqa: UP007 (Drake's yaml reads typing.Union)


def stone_tops(terrain) -> list[Polygon]:
    """The stones' top faces (world x-y polygons [m]); [] for flat ground."""
    return [s.polygon() for s in terrain.all_stones()]


def sole_about_reference(yaw: float) -> np.ndarray:
    """The sole's corners (4, 2) [m] relative to the contact reference point, for a level
    foot at `yaw` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = sole_polygon_in_foot() - contact_reference_point_in_foot()[:2]
    return local @ np.array([[c, s], [-s, c]])


def foothold(top: Polygon, yaw: float, margin: float = 0.0) -> Polygon:
    """Sec. 5.2: the stone `top` shrunk by the foot: where the contact reference point of a
    level foot at `yaw` [rad] may be with the whole sole on the stone (the Minkowski
    difference top - sole, the intersection of `top` shifted back by each sole corner; exact
    for a convex stone), and with the sole at least `margin` [m] inside the stone's edges.
    Empty if the sole does not fit."""
    if margin > 0:
        top = top.buffer(-margin, join_style="mitre")
        if top.is_empty:
            return Polygon()
    region = top
    for dx, dy in sole_about_reference(yaw):
        region = region.intersection(translate(top, -dx, -dy))
        if region.is_empty:
            return Polygon()
    return region if isinstance(region, Polygon) and region.area > 0 else Polygon()


def footholds(tops: list[Polygon], yaw: float, margin: float = 0.0) -> list[Polygon]:
    """foothold of each stone top the foot fits on (the others dropped)."""
    return [f for f in (foothold(t, yaw, margin) for t in tops) if not f.is_empty]


def sole_overhang(sole: Polygon, tops: list[Polygon]) -> float:
    """The fraction [0, 1] of `sole`'s area not on any stone top (the touchdown figure of
    merit of the stepping-stone benchmark)."""
    if sole.area <= 0:
        return math.nan
    on = shapely.union_all([sole.intersection(t) for t in tops]).area if tops else 0.0
    return max(0.0, 1.0 - on / sole.area)


class RegionsNear:
    """Polygons looked up by bounding box: `near(x, y, radius)` returns those whose box comes
    within `radius` [m] of (x, y) in each axis, without a shapely call (a vectorized bound
    check each control tick over a course of dozens of stones)."""

    def __init__(self, polygons: list[Polygon]):
        self.polygons = list(polygons)
        self._bounds = (np.array([p.bounds for p in self.polygons]) if self.polygons
                        else np.zeros((0, 4)))

    def near(self, x: float, y: float, radius: float) -> list[Polygon]:
        b = self._bounds
        hit = (b[:, 0] <= x + radius) & (b[:, 2] >= x - radius) & (b[:, 1] <= y + radius) & (b[:, 3] >= y - radius)
        return [self.polygons[i] for i in np.flatnonzero(hit)]


def register_terrain(plant, terrain, properties, floor_name: str = "ground") -> list:
    """Registers `terrain`'s collision geometry (with the contact `properties`) and visual
    geometry on `plant`'s world body; returns the collision GeometryIds. Flat ground: one
    HalfSpace at z = 0. Stepping stones: a box per stone from its top (z = 0) down to the
    floor, and the floor, a HalfSpace at z = -floor_depth."""
    from pydrake.geometry import Box, HalfSpace
    from pydrake.math import RigidTransform, RotationMatrix

    world = plant.world_body()
    if isinstance(terrain, FlatGround):
        return [plant.RegisterCollisionGeometry(world, RigidTransform(), HalfSpace(), floor_name, properties)]
    depth = terrain.floor_depth
    ids = [plant.RegisterCollisionGeometry(world, RigidTransform([0.0, 0.0, -depth]), HalfSpace(),
                                           floor_name, properties)]
    plant.RegisterVisualGeometry(world, RigidTransform([0.0, 0.0, -depth]), Box(20.0, 20.0, 0.01),
                                 f"{floor_name}_visual", np.array([0.25, 0.2, 0.18, 1.0]))
    for i, s in enumerate(terrain.all_stones()):
        X = RigidTransform(RotationMatrix.MakeZRotation(s.yaw), [s.center[0], s.center[1], -0.5 * depth])
        box = Box(s.size[0], s.size[1], depth)
        ids.append(plant.RegisterCollisionGeometry(world, X, box, f"stone_{i}", properties))
        plant.RegisterVisualGeometry(world, X, box, f"stone_{i}_visual", np.array([0.55, 0.55, 0.5, 1.0]))
    return ids
