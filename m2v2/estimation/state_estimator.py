"""Floating-base and CoM state from the IMU estimate and leg kinematics (Sec. 4, Sec. 6.4).

Each foot in contact is assumed not to slip: the point of it that touches the ground is
anchored in the world, and the pelvis position (velocity) is that anchor minus (the rate of)
the pelvis-to-point vector from the encoders and the estimated orientation. A foot that
rolls -- heel strike, the rear foot rising onto its toes -- turns about the edge or corner
it stands on, so that point is the sole's lowest (`rolling_contact_point`), not a fixed
point of the foot. With both feet down the two answers are averaged. The CoM and its
velocity then come from the controller's own MultibodyPlant at the estimated state.
"""


import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import LeafSystem
from shapely.affinity import translate
from shapely.geometry import Point, Polygon
from shapely.ops import nearest_points

from m2v2 import params as check
from m2v2.angles import wrap_angle, yaw_of
from m2v2.model import (
    FOOT_BODIES,
    NUM_JOINTS,
    PELVIS,
    Side,
    contact_reference_point_in_foot,
    joint_position_indices,
    joint_velocity_indices,
    sole_corners_in_foot,
)
from m2v2.terrain import RegionsNear, foothold


@dataclass
class StateEstimatorParams:
    """velocity_cutoff [Hz]: first-order low-pass on the pelvis linear velocity (0: off). At
    25 Hz it takes the encoder-velocity noise in the ICP from ~5 to ~1.5 mm for a 6 ms lag,
    small beside the 0.31 s falling time constant.

    touchdown_settle_time [s], touchdown_blend_time [s]: a foot that has just touched down is
    still moving (it lands at a few dm/s and rolls flat): for the settle time it is re-anchored
    to wherever the other stance foot's estimate puts it and counts for nothing, then its
    weight ramps to that of the other feet over the blend time. Averaged in at once, a
    walking robot's landing foot put 0.3 m/s spikes into the CoM velocity and 10 cm into
    the ICP at every touchdown (BUILD_NOTES.md).

    rolling_contact [m]: the height scale of `rolling_contact_point` -- sole corners more
    than a few of it above the lowest are not taken to touch the ground; 0.2 mm is the value
    we measured best. 0 (the default): the foot is taken to stand on its contact reference
    point however it is tilted. Walking needs the rolling point (its feet roll by up to
    0.3 rad, the fixed point then moves by up to 4 cm and read as the pelvis moving the other
    way); the walking scenarios set it. In the balancing task it cost the forward push
    envelope at 0.05 s pulses 27.5 -> 17.5 N s for reasons not yet found, so it is off by
    default there (BUILD_NOTES.md).

    feet_on_ground: the point a foot stands on is on the ground, z = 0 (the world frame is
    defined on the flat ground the robot starts on), so its anchor's height is set to 0 rather
    than carried over from step to step. Carried over, small errors at each touchdown added
    up: the pelvis read 1 cm too high after 8 walking steps, the swing foot then swung 1 cm
    lower than planned, scuffed, and the robot fell (BUILD_NOTES.md). False (the default,
    and for uneven ground of unknown height): heights carried over; the walking scenarios set
    it, with rolling_contact.

    lift_tolerance [m] (0, the default: off): a contact foot whose standing point leg
    kinematics puts more than this above the other contact foot's -- beyond the difference
    of their anchors' heights, 0 with feet_on_ground -- is not on the ground, and counts for
    nothing while the other foot does (grounded_weights). After a sideways recovery step the
    rear foot, still a stance foot in loading, rolled -1 rad and rose 12 cm, and averaged in
    it put the ICP estimate 10 cm off within 20 ms and then a metre (BUILD_NOTES.md, "Push
    recovery while walking"). Balancing, the unloaded rear foot after a recovery step rose
    and slid 20 cm (BUILD_NOTES.md, "Sweeps and robustness").

    max_anchor_roll [rad] (with rolling_contact; 0, the default: off): likewise a contact foot
    rolled about its own length by more than this, while the other contact foot is not: the
    same rear foot rolled -0.18, -0.66 rad in 30 ms about its inner edge, and leg kinematics
    cannot follow a foot turning that fast about a moving edge (undisturbed walking rolls the
    feet by 0.02 rad at most; they pitch, heel and toe, which this leaves alone).

    anchor_on_stones [bool] (True, the default; it acts only on stepping stones, where the
    estimator is given the stone tops: on flat ground there is nothing to act on): the
    stones are known exactly (Sec. 5.2), and a foot that has landed and settled flat stands
    on one, so its estimated footprint must lie on that stone's top. When the foot's settling
    ends, an estimate that puts a flat contact foot's sole off its stone (by more than
    stone_slack [m]) is wrong by at least that much: the whole estimate (every anchor, the
    pelvis) is moved by the smallest horizontal shift that puts each flat contact foot back
    (terrain_correction). Leg kinematics drifts by about 2 mm a step, and the controller
    aims the steps at stones known in the world through it (BUILD_NOTES.md, "Stepping
    stones"). stone_slack: the true sole may overhang its stone a little (up to 3 % of its
    area, about 6 mm of its length, in the measured runs), and the estimated yaw is a few
    mrad off; within that no correction is made.

    new_foot_slip [m] (0, the default: off): in double support, once the two contact feet's
    standing points are further apart (horizontally) than their anchors by more than this,
    one foot has slid, and it is taken to be the newer one: its anchor moves by the
    difference, so the pelvis follows the older foot. On the stepping stones the landing foot,
    hardly loaded in loading, rose onto its toes and slid 5-6 mm forward as its heel came down
    under load (course 101, 8.96-9.01 s), and leg kinematics, assuming still feet, read this
    as the estimate falling behind: 4 mm a step, the drift that the late falls on the stones
    came from (BUILD_NOTES.md, "Stepping stones", third pass). `stepping_stones.yaml` sets it.

    heading_kp [1/s], heading_ki [1/s^2] (both 0, the defaults: off): the IMU filter's yaw
    is unobservable from gravity and drifts with the gyro's z bias; a foot standing on the
    ground holds its yaw, so leg kinematics gives a heading reference as it gives a position
    one. On the stepping stones the yaw drifted 7 mrad by 20 s with the gyro's 0.3 mrad/s
    bias, every 0.35 m step was turned by it, and the feet landed 1.5-4 cm to the side of
    their stones by 20-24 s (BUILD_NOTES.md, "Stepping stones", fourth pass). The reference
    foot's yaw is anchored where the estimate puts it, then the estimated yaw is pulled
    toward the one that keeps the foot at its anchored yaw, by the proportional gain
    heading_kp and an integral heading_ki that learns the gyro's z bias (heading_correction;
    the complementary filter of ImuEstimatorParams' kp, ki, about the vertical).
    The reference is the stance foot of a single support only, from heading_settle_time [s]
    after its touchdown; in double support and before it the gyro alone, and the contact
    feet's yaws are re-anchored wherever the estimate puts them. Walking on the stones the
    stance foot held its yaw to 0.3 mrad through every single support, but in double support
    the landing foot turned by up to 30 mrad as its heel came down, the other by up to 5 mrad
    at the impact, and the left by 7 mrad as the weight shifted at the walk's start (course
    101, read on ground truth; that 7 mrad, taken as a reference, put a 6 mrad error in the
    estimate). heading_turn [rad]: a stance foot whose yaw leg kinematics puts further than
    this from its anchor has itself turned (the gyro drifts 0.3 mrad/s, the kinematic yaw
    jitters by well under 1 mrad): it is re-anchored where it is and the gyro alone holds the
    yaw (a foot spinning on a corner of its sole turned by 0.2-0.6 rad in 0.1 s,
    BUILD_NOTES.md, "Stepping stones"). `stepping_stones.yaml` sets the gains.
    """

    velocity_cutoff: float = 25.0
    touchdown_settle_time: float = 0.03
    touchdown_blend_time: float = 0.05
    rolling_contact: float = 0.0
    feet_on_ground: bool = False
    lift_tolerance: float = 0.0
    max_anchor_roll: float = 0.0
    anchor_on_stones: bool = True
    stone_slack: float = 0.005
    new_foot_slip: float = 0.0
    heading_kp: float = 0.0
    heading_ki: float = 0.0
    heading_settle_time: float = 0.2
    heading_turn: float = 0.003

    def validate(self, where: str = "estimator.state") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "velocity_cutoff", self.velocity_cutoff)
        check.nonnegative(where, "rolling_contact", self.rolling_contact)
        check.nonnegative(where, "touchdown_settle_time", self.touchdown_settle_time)
        check.nonnegative(where, "touchdown_blend_time", self.touchdown_blend_time)
        check.nonnegative(where, "lift_tolerance", self.lift_tolerance)
        check.nonnegative(where, "max_anchor_roll", self.max_anchor_roll)
        check.nonnegative(where, "stone_slack", self.stone_slack)
        check.nonnegative(where, "new_foot_slip", self.new_foot_slip)
        check.nonnegative(where, "heading_kp", self.heading_kp)
        check.nonnegative(where, "heading_ki", self.heading_ki)
        check.nonnegative(where, "heading_settle_time", self.heading_settle_time)
        check.positive(where, "heading_turn", self.heading_turn)


#: The sole's corners (4, 3) in the foot frame [m].
SOLE_CORNERS = sole_corners_in_foot()


def grounded_weights(weight: np.ndarray, rel_p: np.ndarray, contact: np.ndarray, tolerance: float) -> np.ndarray:
    """The feet's weights (2,) with a contact foot zeroed whose standing point (rel_p (2, 3)
    [m], relative to the pelvis, less the foot's anchor where that is not at z = 0) is more
    than `tolerance` [m] above the other contact foot's: on the ground both are at their
    anchors, so the higher one has left it. Unchanged unless both feet are in contact and
    the other keeps a weight."""
    if not (contact[0] and contact[1]) or tolerance <= 0:
        return weight
    dz = float(rel_p[0][2] - rel_p[1][2])
    high = 0 if dz > tolerance else 1 if dz < -tolerance else None
    if high is None or weight[1 - high] <= 0:
        return weight
    out = weight.copy()
    out[high] = 0.0
    return out


def upright_weights(weight: np.ndarray, R_feet: np.ndarray, contact: np.ndarray, max_roll: float) -> np.ndarray:
    """The feet's weights (2,) with a contact foot zeroed that is rolled about its own x axis
    (R_feet (2, 3, 3) world-from-foot) by more than `max_roll` [rad] while the other contact
    foot is not and keeps a weight; unchanged otherwise."""
    if not (contact[0] and contact[1]) or max_roll <= 0:
        return weight
    rolled = [abs(math.atan2(float(R[2, 1]), float(R[2, 2]))) > max_roll for R in R_feet]
    if rolled[0] == rolled[1]:
        return weight
    high = 0 if rolled[0] else 1
    if weight[1 - high] <= 0:
        return weight
    out = weight.copy()
    out[high] = 0.0
    return out


#: A contact foot counts as flat (its footprint is its sole, level, at its yaw) while its sole's
#: normal is within this [rad] of vertical; a foot pitched onto its toes or heel is not
#: constrained by its stone's footprint.
FLAT_TILT = 0.05
#: Stone tops are looked up this far [m] (bounding boxes) around a foot's reference point.
STONE_REACH = 0.3


def foothold_correction(points: list[np.ndarray], holds: list[Polygon]) -> np.ndarray:
    """The smallest horizontal shift d (2,) [m] with every points[k] + d in holds[k] (each
    foot's reference point (2,) [m, world] and the region it must lie in: its stone shrunk
    by the sole, grown by the slack): the point nearest the origin of the intersection of
    the holds each moved back by its point. Zero when every point is already in its hold.
    If the holds cannot all be met, the first alone (the foot that has just settled: the
    others were checked when they settled). No holds: zero."""
    if not holds:
        return np.zeros(2)
    moved = [translate(h, -float(p[0]), -float(p[1])) for p, h in zip(points, holds)]
    feasible = moved[0]
    for m in moved[1:]:
        both = feasible.intersection(m)
        if both.is_empty:
            feasible = moved[0]
            break
        feasible = both
    origin = Point(0.0, 0.0)
    if feasible.is_empty or feasible.covers(origin):
        return np.zeros(2)
    return np.array(nearest_points(feasible, origin)[0].coords[0])


def absorb_new_foot_slip(anchors: np.ndarray, rel_p: np.ndarray, since: np.ndarray, contact: np.ndarray,
                         tolerance: float) -> np.ndarray:
    """The anchors (2, 3) [m, world] with the newer contact foot's (the later `since` [s])
    moved horizontally by the residual (rel_p[new] - rel_p[old]) - (anchors[new] - anchors[old])
    (rel_p (2, 3) [m]: the feet's standing points relative to the pelvis) when that exceeds
    `tolerance` [m]: two still feet keep their distance, so a change of it is a slide, and the
    foot that has just landed is the one hardly loaded. Unchanged unless both feet are in
    contact and tolerance > 0."""
    if tolerance <= 0 or not (contact[0] and contact[1]):
        return anchors
    new = 0 if since[0] > since[1] else 1
    old = 1 - new
    r = (rel_p[new, :2] - rel_p[old, :2]) - (anchors[new, :2] - anchors[old, :2])
    if math.hypot(float(r[0]), float(r[1])) <= tolerance:
        return anchors
    out = anchors.copy()
    out[new, :2] += r
    return out


def heading_error(yaws: np.ndarray, anchored: np.ndarray, weight: np.ndarray) -> float:
    """The yaw [rad] to add to the estimate to put the feet at their anchored yaws: the
    weighted (weight (2,), summing to 1 or all zero: no reference) mean of anchored - yaws
    (each (2,) [rad]), wrapped to (-pi, pi]."""
    e = 0.0
    for i in range(2):
        if weight[i] > 0:
            d = float(anchored[i] - yaws[i])
            e += float(weight[i]) * wrap_angle(d)
    return e


def heading_step(correction: float, integral: float, error: float, dt: float, kp: float,
                 ki: float) -> tuple[float, float]:
    """One tick of the yaw correction [rad] added to the IMU filter's yaw, and of the integral
    of its error [rad s]: d(correction)/dt = kp error + ki integral (kp [1/s], ki [1/s^2]).
    With a gyro z bias beta [rad/s] the integral settles where ki integral = -beta and the
    correction then grows as the IMU's yaw drifts, with no error left; kp alone leaves
    beta / kp."""
    integral = integral + error * dt
    return correction + (kp * error + ki * integral) * dt, integral


def turn_about_z(quat: np.ndarray, w_world: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """World-from-pelvis quaternion quat [w, x, y, z] and angular velocity w_world (3) [rad/s,
    world] with the world turned by `angle` [rad] about its vertical (the quaternion
    premultiplied by that turn, the velocity's horizontal part turned with it)."""
    c, s = math.cos(0.5 * angle), math.sin(0.5 * angle)
    w, x, y, z = map(float, quat)
    q = np.array([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w])
    ca, sa = math.cos(angle), math.sin(angle)
    wx, wy, wz = map(float, w_world)
    return q, np.array([ca * wx - sa * wy, sa * wx + ca * wy, wz])


def hold_of(point: np.ndarray, yaw: float, tops: list[Polygon], slack: float) -> Polygon | None:
    """The region a level foot at `yaw` [rad] whose reference point is near `point` (2,) [m]
    stands in: the foothold (m2v2.terrain.foothold, margin 0) of the stone top nearest the
    point, grown by `slack` [m]; None when no stone is near or the sole does not fit."""
    if not tops:
        return None
    p = Point(float(point[0]), float(point[1]))
    hold = foothold(min(tops, key=p.distance), yaw)
    if hold.is_empty:
        return None
    return hold.buffer(slack, join_style="mitre") if slack > 0 else hold


def rolling_contact_point(R_world_foot: np.ndarray, scale: float) -> np.ndarray:
    """The point of the sole (3,) [m, foot frame] a foot standing on flat ground turns about:
    the mean of its corners weighted by exp(-(height above the lowest corner) / scale), with
    heights from the foot's world orientation `R_world_foot` (3, 3). Flat: the sole's
    centroid (the contact reference point); pitched onto its toes or heel: the middle of that
    edge; rolled onto a corner: the corner. scale = 0: the contact reference point always.

    Where the foot really is flat any of its points is as good (none moves); where it rolls,
    the points of the edge it rolls on are the ones that stay put."""
    if scale <= 0:
        return contact_reference_point_in_foot()
    return np.array(_rolling_point(R_world_foot, scale))


def _rolling_point(R_world_foot: np.ndarray, scale: float) -> list[float]:
    """rolling_contact_point (scale > 0) as a list of floats. The two products stay numpy's
    (BLAS's summation order), the exponential numpy's (its SIMD exp, not libm's); the
    elementwise steps are the same IEEE operations on floats, and numpy sums 4 elements in
    order, so this equals w @ SOLE_CORNERS / w.sum() to the bit at a third of the cost."""
    z = (SOLE_CORNERS @ R_world_foot[2]).tolist()
    low = min(z)
    w = np.exp([-(h - low) / scale for h in z])
    cx, cy, cz = (w @ SOLE_CORNERS).tolist()
    w0, w1, w2, w3 = w.tolist()
    total = ((w0 + w1) + w2) + w3
    return [cx / total, cy / total, cz / total]


def _feet_kinematics(plant: MultibodyPlant, context, feet, points: np.ndarray, rolling_scale: float
                     ) -> tuple[list[list[float]], list[list[float]], list[np.ndarray]]:
    """leg_kinematics' feet on Python floats: the standing points' positions and velocities
    relative to the pelvis (two [x, y, z] lists each) and the feet's world orientations ((3, 3)
    views of the plant's 4 x 4 poses). With rolling_scale > 0 the rolling contact points are
    written into `points` (2, 3) [m, foot frame]; otherwise it is only read. R @ point stays
    numpy's (on the plant's column-major array, whose layout picks BLAS's kernel); the sums
    are elementwise, so the same bits as on arrays."""
    rel_p, rel_v, rotations = [], [], []
    for i, body in enumerate(feet):
        X = plant.EvalBodyPoseInWorld(context, body)
        V = plant.EvalBodySpatialVelocityInWorld(context, body)
        # The pose as one 4 x 4 array (one pybind call instead of three): R is a view of it,
        # the same numbers, and BLAS reads it with its leading dimension (the same products).
        M = X.GetAsMatrix4()
        R = M[:3, :3]
        if rolling_scale > 0:
            points[i] = _rolling_point(R, rolling_scale)
        rx, ry, rz = (R @ points[i]).tolist()
        px, py, pz = M[:3, 3].tolist()
        wx, wy, wz, vx, vy, vz = V.get_coeffs().tolist()   # [w; v]: one call for both halves
        rel_p.append([px + rx, py + ry, pz + rz])
        rel_v.append([vx + (wy * rz - wz * ry), vy + (wz * rx - wx * rz), vz + (wx * ry - wy * rx)])
        rotations.append(R)
    return rel_p, rel_v, rotations


def leg_kinematics(plant: MultibodyPlant, context, feet, points: np.ndarray | None = None,
                   rolling_scale: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """At `context` (the pelvis at the origin, not translating): each foot's contact point
    (`points` (2, 3) [m, foot frame], or the rolling contact point at `rolling_scale` when
    None), those points (2, 3) [m] and their velocities (2, 3) [m/s] relative to the pelvis,
    in world axes, the feet's world orientations (2, 3, 3), and the CoM (3) [m] and its
    velocity (3) [m/s] likewise. One kinematics pass: the feet from the plant's cached body
    poses and spatial velocities (v_F + w_F x r equals the translational Jacobian times v to
    rounding)."""
    points = np.empty((2, 3)) if points is None else points   # given points are only read
    rel_p, rel_v, rotations = _feet_kinematics(plant, context, feet, points, rolling_scale)
    return (points, np.array(rel_p), np.array(rel_v), np.array(rotations),
            plant.CalcCenterOfMassPositionInWorld(context),
            plant.CalcCenterOfMassTranslationalVelocityInWorld(context))


def _rotate_shift(R: list[list[float]], d: list[float]) -> list[float]:
    """R (3 x 3 nested lists) times d (3) as np.einsum("fij,fj->fi") computes each foot's row:
    (r0 d0 + r2 d2) + r1 d1 (its reduction order for this layout; a test holds the two equal
    to the bit)."""
    d0, d1, d2 = d
    return [(r0 * d0 + r2 * d2) + r1 * d1 for r0, r1, r2 in R]


def _ramp(a: float) -> float:
    """np.clip(a, 0, 1) on a float."""
    return 0.0 if a < 0.0 else 1.0 if a > 1.0 else a


def _as_slice(indices: np.ndarray):
    """`indices` as a slice when they run contiguously upward (the same elements), else as given."""
    i = [int(k) for k in indices]
    if i and i == list(range(i[0], i[0] + len(i))):
        return slice(i[0], i[0] + len(i))
    return indices


_SIDES = tuple(Side)   # (iterating the enum class itself costs ~1 us a time)


def _all_finite(*vectors) -> bool:
    """Every element of every vector (float lists) is finite."""
    return all([all(map(math.isfinite, v)) for v in vectors])


class StateEstimator(LeafSystem):
    """Estimated plant state and CoM of M2V2, from what the real robot senses.

    Inputs:  `pelvis_orientation` (4, quaternion [w, x, y, z], world from pelvis),
             `pelvis_angular_velocity` (3, rad/s, world), `joint_state` (24: q rad, v rad/s,
             joint order m2v2.model.JOINT_NAMES), `feet_in_contact` (2: left, right; > 0.5 means
             in contact, e.g. from the state machine).
    Outputs: `estimate_valid` (1: 1 until an input or the estimate is not finite, then 0 for
             good, the other outputs holding their last finite values),
             `estimated_state` (nq + nv, the plant's [q; v] layout), `com` (3, m, world),
             `com_velocity` (3, m/s, world), `pelvis_velocity` (3, m/s, world: the linear
             velocity of estimated_state). All are discrete state updated every `period` s
             (state output ports of their own groups; the foot anchors (2 x 3) [m, world],
             the points of the feet they anchor (2 x 3) [m, foot frames], the last contact
             flags (2) and the contact start times (2) [s] are one more).
    `initial_state` ([q; v]): the known starting configuration, which defines the world frame
    (where the feet are anchored) and is the output until the first update. Updates run at
    `offset` [s] within each period.
    `stone_tops` (world x-y Polygons [m] of the stepping stones' tops, m2v2.terrain.stone_tops;
    None or [] on flat ground): with params.anchor_on_stones, a settled flat foot's estimated
    footprint is kept on its stone (foothold_correction), and one more output,
    `terrain_correction` (2) [m, world x, y], is the sum of the shifts made so far (a state
    output port; not declared when there are no stones, so flat-ground diagrams are unchanged).
    With params.heading_kp or heading_ki > 0 the IMU's orientation is turned about the
    vertical by a correction that keeps the contact feet at their anchored yaws (heading_step;
    the feet's yaws (2) [rad] are one more state group), and one more output,
    `heading_correction` (2: the correction [rad] and the integral of its error [rad s], so
    -heading_ki times it is the gyro z bias learnt [rad/s]); off, neither is declared.
    """

    def __init__(self, plant: MultibodyPlant, instance: ModelInstanceIndex, period: float,
                 initial_state: np.ndarray,
                 params: StateEstimatorParams = StateEstimatorParams(), offset: float = 0.0,
                 stone_tops: list[Polygon] | None = None):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()   # scratch: set every update
        self._dt = period
        self._alpha = (1.0 - np.exp(-2 * np.pi * params.velocity_cutoff * period)
                       if params.velocity_cutoff > 0 else 1.0)
        self._iq = joint_position_indices(plant, instance)
        self._iv = joint_velocity_indices(plant, instance)
        pelvis = plant.GetBodyByName(PELVIS, instance)
        # The floating base's coordinates, from the plant: quaternion (4) then position (3)
        # in q; angular velocity (3) then linear velocity (3), both world, in v.
        qs, vs = pelvis.floating_positions_start(), pelvis.floating_velocities_start_in_v()
        self._quaternion, self._position = slice(qs, qs + 4), slice(qs + 4, qs + 7)
        self._angular, self._linear = slice(vs, vs + 3), slice(vs + 3, vs + 6)
        self._feet = [plant.GetBodyByName(FOOT_BODIES[s], instance) for s in Side]
        self._point = contact_reference_point_in_foot()
        self._fixed_points = np.tile(self._point, (2, 1))   # both feet on it (rolling off)
        self._fixed_list = self._fixed_points.reshape(6).tolist()
        self._rolling = params.rolling_contact
        self._on_ground = params.feet_on_ground
        self._lift_tolerance = params.lift_tolerance
        self._max_roll = params.max_anchor_roll if params.rolling_contact > 0 else 0.0
        self._slip = params.new_foot_slip
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        # The same indices as slices where they are contiguous (they are: one slice assignment
        # instead of fancy indexing), and the velocity ones shifted into x = [q; v].
        nq = self._nq
        self._iq = _as_slice(self._iq)
        self._iv_x = _as_slice(self._iv + nq)
        self._angular_x = slice(nq + self._angular.start, nq + self._angular.stop)
        self._linear_x = slice(nq + self._linear.start, nq + self._linear.stop)
        self._alpha = float(self._alpha)
        self._blend_scale = max(params.touchdown_blend_time, 1e-9)

        self._orientation_in = self.DeclareVectorInputPort("pelvis_orientation", 4)
        self._angular_velocity_in = self.DeclareVectorInputPort("pelvis_angular_velocity", 3)
        self._joints_in = self.DeclareVectorInputPort("joint_state", 2 * NUM_JOINTS)
        self._contact_in = self.DeclareVectorInputPort("feet_in_contact", 2)
        initial_state = np.asarray(initial_state, dtype=float)
        ctx = self._context
        plant.SetPositionsAndVelocities(ctx, initial_state)
        anchors = np.array([plant.EvalBodyPoseInWorld(ctx, f).multiply(self._point) for f in self._feet])
        self._state = self.DeclareDiscreteState(initial_state)
        self._com = self.DeclareDiscreteState(plant.CalcCenterOfMassPositionInWorld(ctx))
        self._com_velocity = self.DeclareDiscreteState(plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx))
        # The update's memory, one group (one read and one write a tick instead of four): the
        # feet's anchors (6), the points of the feet they anchor (6, standing flat), the last
        # contact flags (2) and the contact start times (2, standing since forever: settled).
        self._memory = self.DeclareDiscreteState(np.concatenate(
            [anchors.reshape(6), np.tile(self._point, 2), np.ones(2), np.full(2, -np.inf)]))
        self._settle, self._blend = params.touchdown_settle_time, params.touchdown_blend_time
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("estimated_state", self._state)
        self.DeclareStateOutputPort("com", self._com)
        self.DeclareStateOutputPort("com_velocity", self._com_velocity)
        # The pelvis velocity alone, for the IMU filter's acceleration compensation.
        linear = slice(self._nq + self._linear.start, self._nq + self._linear.stop)
        self.DeclareVectorOutputPort(
            "pelvis_velocity", 3, lambda c, o: o.SetFromVector(c.get_discrete_state(self._state).value()[linear]),
            {self.discrete_state_ticket(self._state)})
        # Latched: once an input or the estimate is not finite, the outputs hold their last
        # finite values (no NaN reaches the controller, whose plant would refuse it) and this
        # says the estimate is no longer to be believed.
        self._valid = self.DeclareDiscreteState(np.ones(1))
        self.DeclareStateOutputPort("estimate_valid", self._valid)
        self._stones = RegionsNear(stone_tops) if (stone_tops and params.anchor_on_stones) else None
        self._slack = params.stone_slack
        if self._stones is not None:
            self._correction = self.DeclareDiscreteState(np.zeros(2))
            self.DeclareStateOutputPort("terrain_correction", self._correction)
        self._heading_kp, self._heading_ki = params.heading_kp, params.heading_ki
        self._heading_settle = params.heading_settle_time
        self._heading_turn = params.heading_turn
        self._heading = self._heading_kp > 0 or self._heading_ki > 0
        if self._heading:
            # The feet's anchored yaws (2) [rad] (the initial state's), then the yaw correction
            # [rad] added to the IMU filter's and the integral of its error [rad s].
            self._yaw_anchors = self.DeclareDiscreteState(
                np.array([yaw_of(plant.EvalBodyPoseInWorld(ctx, f).rotation().matrix()) for f in self._feet]))
            self._heading_state = self.DeclareDiscreteState(np.zeros(2))
            self.DeclareStateOutputPort("heading_correction", self._heading_state)

    def _on_stones(self, pelvis_p, rel_p, pivots, R_feet, contact, settled) -> np.ndarray:
        """The shift (2,) [m] that puts the flat contact feet's footprints back on their stones,
        when the foot `settled` (its index) has just finished settling; zero if it is not flat."""
        points, holds = [], []
        for i in [settled, *(j for j in Side if j != settled and contact[j])]:
            R = R_feet[i]
            if R[2, 2] < math.cos(FLAT_TILT):
                if i == settled:
                    return np.zeros(2)
                continue
            ref = (pelvis_p + rel_p[i] + R @ (self._point - pivots[i]))[:2]
            hold = hold_of(ref, yaw_of(R),
                           self._stones.near(float(ref[0]), float(ref[1]), STONE_REACH), self._slack)
            if hold is None:
                if i == settled:
                    return np.zeros(2)
                continue
            points.append(ref)
            holds.append(hold)
        return foothold_correction(points, holds)

    def _update(self, context, discrete_state):
        # On Python floats: the arrays here are 2 x 3 and numpy's per-call overhead was most of
        # the cost. Every step is the same IEEE operation in the same order as the array
        # arithmetic it replaced (elementwise, sums of two in order); the products that are
        # not elementwise (R @ point, the rolling point's) stay numpy's.
        xd = context.get_discrete_state()
        quat = self._orientation_in.Eval(context)
        w_world = self._angular_velocity_in.Eval(context)
        joints = self._joints_in.Eval(context)
        flags = self._contact_in.Eval(context).tolist()
        contact = [flags[0] > 0.5, flags[1] > 0.5]
        if xd.value(self._valid)[0] < 0.5 or not _all_finite(quat.tolist(), w_world.tolist(), joints.tolist()):
            discrete_state.set_value(self._valid, np.zeros(1))
            return
        if self._heading:
            yaw_anchors = xd.value(self._yaw_anchors).copy()
            yaw_correction, yaw_integral = xd.value(self._heading_state)
            quat, w_world = turn_about_z(quat, w_world, yaw_correction)
            # The gyro's z bias learnt (-ki integral) out of the yaw rate, too (turn_about_z's
            # array is a new one: changed in place).
            w_world[2] += self._heading_ki * yaw_integral
        memory = xd.value(self._memory).tolist()
        anchors = [memory[0:3], memory[3:6]]
        previous_contact = [memory[12] > 0.5, memory[13] > 0.5]
        previous = xd.value(self._state)
        previous_pelvis = previous[self._position].tolist()
        previous_pelvis_v = previous[self._linear_x].tolist()

        # Kinematics with the pelvis at the origin and not translating.
        x = np.zeros(self._nq + self._nv)
        x[self._quaternion] = quat
        x[self._iq] = joints[:NUM_JOINTS]
        x[self._angular_x] = w_world
        x[self._iv_x] = joints[NUM_JOINTS:]
        plant, ctx = self._plant, self._context
        plant.SetPositionsAndVelocities(ctx, x)
        if self._rolling > 0:
            pivots = np.empty((2, 3))
            rel_p, rel_v, rotations = _feet_kinematics(plant, ctx, self._feet, pivots, self._rolling)
            # A foot standing still that rolls onto another point of its sole: the new point
            # is where the old one is plus the sole between them (the foot has not moved).
            now = pivots.tolist()
            for i in _SIDES:
                if contact[i] and previous_contact[i]:
                    d = [a - b for a, b in zip(now[i], memory[6 + 3 * i:9 + 3 * i])]
                    anchors[i] = [a + s for a, s in zip(anchors[i], _rotate_shift(rotations[i].tolist(), d))]
                else:
                    anchors[i] = [a + 0.0 for a in anchors[i]]
        else:
            pivots = self._fixed_points
            rel_p, rel_v, rotations = _feet_kinematics(plant, ctx, self._feet, pivots, 0.0)
        com_rel = plant.CalcCenterOfMassPositionInWorld(ctx).tolist()
        com_v_rel = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx).tolist()
        t = context.get_time()
        since = memory[14:16]
        correction = xd.value(self._correction) if self._stones is not None else None
        if self._heading:
            yaws = np.array([yaw_of(R) for R in rotations])
        for i in _SIDES:
            if contact[i] and not previous_contact[i]:
                anchors[i] = [p + r for p, r in zip(previous_pelvis, rel_p[i])]   # touchdown: the foot is here now
                since[i] = t
                if self._heading:
                    yaw_anchors[i] = yaws[i]
        if self._on_ground:
            anchors[0][2] = anchors[1][2] = 0.0
        if self._slip > 0 and contact[0] and contact[1]:
            anchors = absorb_new_foot_slip(np.array(anchors), np.array(rel_p), np.array(since), contact,
                                           self._slip).tolist()
        if contact[0] or contact[1]:
            # Each contact foot's weight: 0 while it settles, then ramping to 1.
            age = [(t - s) - self._settle for s in since]
            weight = [_ramp(a / self._blend_scale) if c else 0.0 for a, c in zip(age, contact)]
            if weight[0] + weight[1] == 0:
                weight = [float(c) for c in contact]      # every foot is new (after a flight)
            if self._lift_tolerance > 0:
                # Heights above each foot's anchor: on the ground both are the anchors'.
                heights = [[r - a for r, a in zip(rp, an)] for rp, an in zip(rel_p, anchors)]
                weight = grounded_weights(weight, heights, contact, self._lift_tolerance)
            if self._max_roll > 0:
                weight = upright_weights(weight, rotations, contact, self._max_roll)
            total = weight[0] + weight[1]
            weight = [weight[0] / total, weight[1] / total]
            pelvis_p, pelvis_v_raw = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            for i in _SIDES:
                if contact[i]:
                    w = weight[i]
                    pelvis_p = [s + w * (a - r) for s, a, r in zip(pelvis_p, anchors[i], rel_p[i])]
                    pelvis_v_raw = [s + w * -v for s, v in zip(pelvis_v_raw, rel_v[i])]
            for i in _SIDES:
                if contact[i] and age[i] < 0 and weight[i] == 0:
                    anchors[i] = [p + r for p, r in zip(pelvis_p, rel_p[i])]   # settling: it goes where the pelvis says
                    if self._heading:
                        yaw_anchors[i] = yaws[i]
            if self._heading:
                # The reference is the one stance foot of a single support, from
                # heading_settle_time after its touchdown: in double support the feet turn
                # (the landing foot as its heel comes down, the other at the impact and as the
                # weight shifts). Without it every contact foot's yaw goes where the estimate
                # puts it.
                reference = not ((contact[0] and contact[1])
                                 or t - max(since[i] for i in _SIDES if contact[i]) < self._heading_settle)
                error = heading_error(yaws, yaw_anchors, np.array(contact, dtype=float)) if reference else 0.0
                if not reference or abs(error) > self._heading_turn:
                    # (More than heading_turn off its anchor, the foot itself has turned.)
                    mask = np.array(contact)
                    yaw_anchors[mask] = yaws[mask]
                    error = 0.0
                # Applied from the next tick (this one's kinematics used the correction so far).
                yaw_correction, yaw_integral = heading_step(yaw_correction, yaw_integral, error, self._dt,
                                                            self._heading_kp, self._heading_ki)
            if self._stones is not None:
                # The tick a foot finishes settling (it is flat and still by now): the known
                # stone under it corrects the whole estimate, all anchors and the pelvis alike
                # (the error is the estimate's drift, common to both feet).
                for i in _SIDES:
                    if contact[i] and abs(age[i]) < 0.5 * self._dt:
                        d = self._on_stones(np.array(pelvis_p), np.array(rel_p), pivots, np.array(rotations),
                                            contact, i)
                        if d.any():
                            dx, dy = d.tolist()
                            for j in _SIDES:
                                if contact[j]:
                                    anchors[j][0] += dx
                                    anchors[j][1] += dy
                            pelvis_p = [pelvis_p[0] + dx, pelvis_p[1] + dy, pelvis_p[2] + 0.0]
                            correction = correction + d
        else:  # flight: coast on the last velocity
            pelvis_v_raw = previous_pelvis_v
            pelvis_p = [p + v * self._dt for p, v in zip(previous_pelvis, pelvis_v_raw)]
        alpha = self._alpha
        pelvis_v = [p + alpha * (r - p) for p, r in zip(previous_pelvis_v, pelvis_v_raw)]
        # The inputs were checked finite; the heading turn and the estimate may not be.
        if not (_all_finite(pelvis_p, pelvis_v, com_rel, com_v_rel)
                and (not self._heading or _all_finite(quat.tolist(), w_world.tolist()))):
            discrete_state.set_value(self._valid, np.zeros(1))
            return
        x[self._position] = pelvis_p
        x[self._linear_x] = pelvis_v
        discrete_state.set_value(self._state, x)
        # Moving the floating base by p (at velocity v) moves every body, so the CoM, by p (v):
        # no second kinematics pass.
        discrete_state.set_value(self._com, np.array([c + p for c, p in zip(com_rel, pelvis_p)]))
        discrete_state.set_value(self._com_velocity, np.array([c + v for c, v in zip(com_v_rel, pelvis_v)]))
        discrete_state.set_value(self._memory, np.array(
            anchors[0] + anchors[1] + (now[0] + now[1] if self._rolling > 0 else self._fixed_list)
            + [float(contact[0]), float(contact[1])] + since))
        if self._stones is not None:
            discrete_state.set_value(self._correction, correction)
        if self._heading:
            discrete_state.set_value(self._yaw_anchors, yaw_anchors)
            discrete_state.set_value(self._heading_state, np.array([yaw_correction, yaw_integral]))
