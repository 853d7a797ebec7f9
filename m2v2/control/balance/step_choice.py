"""Which leg steps, and whether one step or two (Sec. 4.2's capture regions, Part 1's N-step
capturability), for a push in any phase of the balancing task.

One step is what the paper's balancing task takes. It is not always possible: a push toward
the stance side carries the ICP past the stance foot on its outer side, where the swing leg
may not go (no cross-over steps: the swing foot would have to pass through the stance leg),
so the 1-step capture region on the swing leg's own side is empty. Then the swing leg takes a
short step now, into the 2-step capture region on its own side (which lands it as close to
the ICP as it may go), and the other leg, now free, takes the step that captures. Standing
or in the weight transfer, the leg that steps is the one whose stance leaves the larger
1-step region: a push during the transfer, with the weight already on one foot, is caught by
standing on that foot, not by lifting it.
"""

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from m2v2.capturability.capture_region import capture_polygons, capture_region
from m2v2.capturability.geometry import disk, unbounded_ground
from m2v2.capturability.n_step import n_step_capture_region
from m2v2.control.footsteps import allowable_cop_regions
from m2v2.model import Side


@dataclass(frozen=True)
class StepCapturability:
    """The 3D-LIPM numbers the choice needs: omega0 [1/s], r_max and l_max [m] (the capture
    region calculator's), step_time [s]: dt_s, the duration of a step (the shortest swing)."""

    omega0: float
    r_max: float
    l_max: float
    step_time: float


def stance_capture_areas(feet_polygons: list[Polygon], reference: np.ndarray, rotation: np.ndarray,
                         stance: Side, icp: np.ndarray, width: float, time_to_step: float,
                         c: StepCapturability) -> tuple[float, float]:
    """Areas [m^2] of the 1-step capture region (Algorithm 1 as the capture region calculator
    has it) and of the 2-step one (two_step_region) when standing on `stance` with the other
    leg stepping to its own side (allowable_cop_regions with `width` [m]). reference (2, 3),
    rotation (2, 3, 3): FeetState's."""
    (A,) = allowable_cop_regions(reference, rotation, stance, width, 1.0)
    ref = reference[stance, :2]
    cp = capture_polygons(feet_polygons[stance], icp, [A], time_to_step, c.omega0, c.r_max, c.l_max)
    one = capture_region(cp, ref).area
    two = two_step_region(feet_polygons[stance], ref, icp, A, time_to_step, c).area
    return float(one), float(two)


def two_step_region(stance_polygon: Polygon, stance_reference: np.ndarray, icp: np.ndarray, own_side: Polygon,
                    time_to_step: float, c: StepCapturability) -> BaseGeometry:
    """Where the first of two steps may put its contact reference point so the robot is
    2-step capturable: within d_1 of where the ICP will be at touchdown, within l_max of the
    stance reference point, and on `own_side` (n_step_capture_region with N = 2). Unlike the
    1-step region, the ICP at that touchdown need not lie over `own_side` (the second step
    goes elsewhere), so C_P is taken on open ground and cut to `own_side` after the offset."""
    ground = unbounded_ground(stance_reference, 1.0)
    return n_step_capture_region(2, stance_polygon, icp, ground, time_to_step, c.omega0, c.r_max, c.l_max,
                                 c.step_time, stance_reference).intersection(own_side)


def stance_for_capture(feet_polygons: list[Polygon], reference: np.ndarray, rotation: np.ndarray,
                       icp: np.ndarray, width: float, time_to_step: float, c: StepCapturability) -> Side | None:
    """The stance foot for a step out of double support: the one whose stance leaves the
    larger 1-step capture region; None when both are empty (nothing to choose by: the caller
    keeps its geometric rule). The 2-step regions are not compared here: sideways, the
    3D-LIPM's 1-step regions of both stances are empty as soon as the ICP is a centimetre
    outside the outer foot, yet the outward step with the leg on the push's side recovers
    20 N s on the robot (see BUILD_NOTES), where a short step first would lose its 0.4 s."""
    areas = {s: stance_capture_areas(feet_polygons, reference, rotation, s, icp, width, time_to_step, c)[0]
             for s in Side}
    best = max(Side, key=lambda s: areas[s])
    return None if areas[best] <= 0.0 else best


def short_step_region(stance_polygon: Polygon, stance_reference: np.ndarray, icp: np.ndarray,
                      own_side: Polygon, time_to_step: float, c: StepCapturability) -> BaseGeometry:
    """Where the swing leg's short step may land (its contact reference point): the 2-step
    capture region on `own_side` (two_step_region); if that is empty too,
    `own_side` within l_max of the stance reference point (put the foot down where it may go,
    nearest the ICP). stance_polygon: the stance foot's; all in world x-y [m]."""
    region = two_step_region(stance_polygon, stance_reference, icp, own_side, time_to_step, c)
    if not region.is_empty and region.area > 0.0:
        return region
    return own_side.intersection(disk(stance_reference, c.l_max, quad_segs=8))
