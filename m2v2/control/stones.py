"""What the walking controller knows of stepping stones (Sec. 4.2, 5.2): exact knowledge of the
stones, from the scenario's terrain object (m2v2.terrain), never copied.

- The allowable CoP regions A for the step's contact reference point are the stones shrunk by
  the foot (m2v2.terrain.foothold: the whole sole on the stone), cut to the no-cross-over
  region of the walking state machine: A = footholds ∩ A_no-cross-over.
- The support polygon of a stance foot is the sole cut to the stone tops it stands on (the
  note of Sec. 4.2: the foot may overhang an edge); the full sole when the estimate puts it on
  none (a missed stone is a fall, detected by the experimenter's fall detector).

- The stance sub-controller is given each stance sole cut the same way (StoneSupport, a thin
  LeafSystem on feet_on_stones): the CoP it places stays on the stone, not on the part of
  the sole over the pit.

Plain functions and one lookup class; the walking state machine and footstep calculator call
them in their allowable-region parts.
"""

import math
from dataclasses import replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from m2v2.capturability.capture_region import foot_support_polygon
from m2v2.capturability.geometry import polygons_of
from m2v2.control.footsteps import keep_in_region, no_cross_over_region
from m2v2.terrain import RegionsNear, footholds, stone_tops

#: Foothold regions are recomputed for the foot's yaw in steps of this [rad] (a foot 0.22 m
#: long turned by 0.01 rad moves its corners by about 1 mm).
YAW_QUANTUM = 0.01
#: A stance foot cut to less than this fraction of its sole counts as off the stones (the
#: estimate, not the stones, is then wrong; the full sole is kept).
MIN_ON_STONE = 0.1
#: How far [m] the footstep calculator may move a step from its initial (on-stone) target to
#: another piece of capture region ∩ A during the swing; beyond that it holds the step. A
#: piece that far off is another stone (often the one behind), and swinging toward it
#: mid-step threw the swing leg backward (a fall in every such case we ran).
MAX_SWITCH = 0.15
#: Pieces of A thinner than this [m^2] are dropped (slivers from touching edges).
MIN_AREA = 1e-6


class StoneRegions:
    """The stones as the controller uses them: their tops and, per foot yaw, their footholds,
    each looked up by position (only the stones within reach are handed on each tick).

    terrain: m2v2.terrain's SteppingStones (or anything with `all_stones()`); margin [m]: the
    footholds keep the sole this far inside each stone's edges (the touchdown accuracy)."""

    def __init__(self, terrain, margin: float = 0.0):
        self.margin = margin
        self.tops = stone_tops(terrain)
        if not self.tops:
            raise ValueError("terrain: stepping stones without a stone")
        self._tops = RegionsNear(self.tops)
        self._holds: dict[int, RegionsNear] = {}

    def tops_near(self, x: float, y: float, radius: float) -> list[Polygon]:
        """The stone tops within `radius` [m] (bounding boxes) of (x, y)."""
        return self._tops.near(x, y, radius)

    def footholds_near(self, x: float, y: float, radius: float, yaw: float) -> list[Polygon]:
        """The footholds (stone shrunk by a sole at `yaw` [rad]) within `radius` of (x, y)."""
        key = round(math.atan2(math.sin(yaw), math.cos(yaw)) / YAW_QUANTUM)
        holds = self._holds.get(key)
        if holds is None:
            holds = self._holds[key] = RegionsNear(footholds(self.tops, key * YAW_QUANTUM, self.margin))
        return holds.near(x, y, radius)


def allowable_on_stones(A: list[Polygon], holds: list[Polygon]) -> list[Polygon]:
    """A ∩ the footholds: each foothold cut to each region of A (convex pieces; slivers and
    lines dropped). [] when no foothold is allowable."""
    out = []
    for h in holds:
        for a in A:
            out.extend(p for p in polygons_of(h.intersection(a)) if p.area > MIN_AREA)
    return out


def footholds_for_step(stones: "StoneRegions", stance_reference, heading: float, swing_side,
                       min_width: float, size: float) -> list[Polygon]:
    """Where the swing_side's step from a stance foot at `stance_reference` (2,) [m] may put
    its reference point: the footholds of the stones within `size` [m] for a sole at
    `heading` [rad], cut to the no-cross-over region of `min_width` [m] laid out along that
    heading (footsteps.no_cross_over_region)."""
    x, y = float(stance_reference[0]), float(stance_reference[1])
    A = [no_cross_over_region(stance_reference, heading, swing_side, min_width, size)]
    return allowable_on_stones(A, stones.footholds_near(x, y, size, heading))


def sole_on_stones(sole: Polygon, tops: list[Polygon]) -> Polygon:
    """A stance sole's support polygon on the stones: the convex hull of sole ∩ tops, or the
    whole sole when that is less than MIN_ON_STONE of it (see the module docstring)."""
    cut = foot_support_polygon(sole, tops) if tops else Polygon()
    if cut.is_empty or cut.area < MIN_ON_STONE * sole.area:
        return sole
    return cut


def support_on_stones(feet_polygons: list[Polygon], legs_in_stance, stones: StoneRegions,
                      reach: float = 0.3) -> Polygon:
    """The support polygon S (Sec. 4.2) with each stance sole cut to the stones under it
    (sole_on_stones), then the convex hull of the stance soles."""
    soles = []
    for i in range(2):
        if legs_in_stance[i]:
            c = feet_polygons[i].centroid
            soles.append(sole_on_stones(feet_polygons[i], stones.tops_near(c.x, c.y, reach)))
    if len(soles) == 1:
        return soles[0]
    return soles[0].union(soles[1]).convex_hull


#: A stance sole counts as overhanging (and is cut for the stance controller) once more than
#: this fraction of its area is off the stones (below it the cut would only cost time).
OVERHANG_TOLERANCE = 1e-3


def feet_on_stones(feet, legs_in_stance, stones: StoneRegions, reach: float = 0.3):
    """`feet` (FeetState) with each stance sole that overhangs its stone replaced by
    sole_on_stones (the hull of sole ∩ tops); `feet` itself when none does. A cut foot has
    no `corners` (its polygon may have up to 8 vertices), so the stance controller reads
    its polygon."""
    polygons = None
    for i in range(2):
        if legs_in_stance[i]:
            sole = feet.polygons[i]
            c = feet.centroid(i)
            cut = sole_on_stones(sole, stones.tops_near(c[0], c[1], reach))
            if cut is not sole and cut.area < (1.0 - OVERHANG_TOLERANCE) * sole.area:
                polygons = list(feet.polygons) if polygons is None else polygons
                polygons[i] = cut
    return feet if polygons is None else replace(feet, polygons=polygons, corners=None)


class StoneSupport(LeafSystem):
    """The feet as the stance sub-controller sees them on stepping stones: each stance sole
    cut to the stone tops under it (feet_on_stones, Sec. 4.2's note); no state.

    Inputs: `feet` (abstract FeetState, world), `legs_in_stance` (2: > 0.5 = stance).
    Output: `feet` (abstract FeetState)."""

    def __init__(self, stones: StoneRegions):
        super().__init__()
        self._stones = stones
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._legs = self.DeclareVectorInputPort("legs_in_stance", 2)
        self.DeclareAbstractOutputPort("feet", lambda: AbstractValue.Make(None), self._calc)

    def _calc(self, context, value):
        value.set_value(feet_on_stones(self._feet.Eval(context), self._legs.Eval(context) > 0.5, self._stones))


def region_on_stones(capture_region: BaseGeometry, A: list[Polygon]) -> list[Polygon]:
    """The capture region cut to the allowable regions (where the footstep calculator may put
    the step on stones): the pieces of C ∩ A; [] when nothing is both."""
    if capture_region.is_empty:
        return []
    return [p for a in A for p in polygons_of(capture_region.intersection(a)) if p.area > MIN_AREA]


def keep_on_stones(point: np.ndarray, pieces: list[Polygon], margin: float,
                   max_move: float = math.inf) -> np.ndarray | None:
    """`point` kept in the nearest of `pieces` (footholds, or capture region ∩ footholds):
    itself if it lies `margin` [m] inside it, else the nearest point that does. Choosing the
    piece first keeps the step on the stone nearest the nominal step (shrinking the union by
    the margin instead would drop a narrow near foothold and send the step to a wider,
    farther stone). A foothold is often thinner than 2 margins (a 0.26 m stone leaves 4 cm
    for a 0.22 m sole): then the margin is halved until something is left, so the step
    still goes to the middle of the thin direction, not onto the edge (on the edge, a
    1 cm touchdown error put the heel off the stone, and the foot rolled off it). No pieces:
    `point`; the nearest piece farther than `max_move` [m]: None (the caller holds its step)."""
    if not pieces:
        return np.asarray(point, dtype=float)
    p = Point(float(point[0]), float(point[1]))
    nearest = min(pieces, key=p.distance)
    if p.distance(nearest) > max_move:
        return None
    m = margin
    for _ in range(4):
        inner = nearest.buffer(-m) if m > 0 else nearest
        if not inner.is_empty:
            return keep_in_region(point, inner, 0.0)
        m *= 0.5
    return np.array(nearest.centroid.coords[0])
