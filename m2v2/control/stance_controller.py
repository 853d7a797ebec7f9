"""Stance sub-controller (Sec. 4.5, Fig. 9): virtual model control of ICP, upper-body
orientation and height through the stance leg(s).

Five modules as plain functions (height 4.5.1, orientation 4.5.2, ICP control 4.5.3, virtual
toe points 4.5.4, virtual support actuators 4.5.5), then the StanceController LeafSystem that
evaluates them every tick on the controller's own MultibodyPlant.

Wrenches are Drake-ordered 6-vectors [torque (3); force (3)], expressed in world, about the
pelvis origin: what a leg exerts on the upper body.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer

from m2v2 import params as check
from m2v2.control import planar
from m2v2.control.planar import Point2, Vertices
from m2v2.model import (
    FOOT_BODIES,
    GRAVITY,
    LEG_JOINTS,
    NUM_JOINTS,
    PELVIS,
    SOLE_HALF_WIDTH,
    SOLE_X,
    Side,
    joint_velocity_indices,
)


# ---------------------------------------------------------------- 4.5.1 upper-body height
def height_force(weight: float, overcompensation: float, height: float, height_velocity: float,
                 desired_height: float, kp: float, kd: float, compensation_fz: float = 0.0) -> float:
    """Net vertical force f_z [N] the stance legs exert on the upper body (Sec. 4.5.1).

    weight [N]: the supported weight (whole robot in double support; body plus stance leg in
    single support); overcompensation: factor > 1 of the paper's constant-force spring;
    kp [N/m], kd [N s/m]: an added height PD on the pelvis height [m] (0, 0 reproduces the
    paper exactly); compensation_fz [N]: W_comp's z-force (single support).
    """
    return (overcompensation * weight + kp * (desired_height - height) - kd * height_velocity
            + compensation_fz)


# ----------------------------------------------------------- 4.5.2 upper-body orientation
def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3): Drake's RollPitchYaw convention, bit for bit."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def orientation_torque(R_actual: np.ndarray, R_desired: np.ndarray, w_actual: np.ndarray,
                       kp: np.ndarray, kd: np.ndarray, compensation_torque=np.zeros(3)) -> np.ndarray:
    """Torque [N m] (3, world) the stance legs exert on the upper body (Sec. 4.5.2).

    PD on the roll, pitch and yaw of R_desired^T R_actual (the actual orientation relative to
    the desired one), about the desired frame's axes; kp [N m/rad], kd [N m s/rad] per axis;
    w_actual [rad/s] world; compensation_torque: W_comp's torque (single support).
    The angles are Drake's RollPitchYaw of the error (to ~3e-15), on floats: the pydrake
    RotationMatrix/RollPitchYaw objects cost ~20 us a tick here.
    """
    return _orientation_torque(R_actual, R_desired, w_actual, np.asarray(kp).tolist(), np.asarray(kd).tolist(),
                               compensation_torque)


def _orientation_torque(R_actual: np.ndarray, R_desired: np.ndarray, w_actual: np.ndarray,
                        kp: list[float], kd: list[float], compensation_torque: np.ndarray) -> np.ndarray:
    """orientation_torque with the gains as float lists (the stance controller's, made once)."""
    E = R_desired.T @ R_actual
    (e00, _, _), (e10, _, _), (e20, e21, e22) = E.tolist()
    r, p, y = math.atan2(e21, e22), math.atan2(-e20, math.hypot(e00, e10)), math.atan2(e10, e00)
    wx, wy, wz = (R_desired.T @ w_actual).tolist()
    local = np.array([-kp[0] * r - kd[0] * wx, -kp[1] * p - kd[1] * wy, -kp[2] * y - kd[2] * wz])
    return R_desired @ local + compensation_torque


# ------------------------------------------------------------------ 4.5.3 ICP control
def _vertices(polygon) -> Vertices:
    """A convex polygon as planar.py's CCW tuple list (accepts a shapely Polygon, an (n, 2)
    array or such a list)."""
    if isinstance(polygon, list) and polygon and isinstance(polygon[0], tuple):
        return polygon
    return planar.ccw(polygon)


def icp_control_inside(icp: np.ndarray, desired_icp: np.ndarray, k_ic: float,
                       polygon, full=None) -> np.ndarray:
    """Desired CoP (2,) [m] for an ICP inside the support polygon (Eq. 2, Fig. 10).

    The tentative CoP r_ic + k_ic (r_ic - r_ic,des) is kept if inside `polygon` (the slightly
    shrunk support polygon; convex: a shapely Polygon or vertices); else it is moved back
    along the line through r_ic and r_ic,des to where that line leaves the polygon. An ICP
    outside the (shrunk) polygon itself gives the polygon point nearest to the tentative CoP;
    or, with `full` (the unshrunk support polygon) given and the ICP inside it, the point
    where that line leaves `full`. Near the edge the nearest point to the tentative CoP can
    lie far along the edge from the ICP: after a sideways recovery step, the ICP 5 cm behind
    the front foot's heel, it was 16 cm behind and inside the ICP on the rear connecting
    edge and drove the ICP out sideways (BUILD_NOTES.md, "Push recovery while walking").
    """
    V = _vertices(polygon)
    ix, iy = float(icp[0]), float(icp[1])
    tx, ty = ix + k_ic * (ix - float(desired_icp[0])), iy + k_ic * (iy - float(desired_icp[1]))
    if planar.covers(V, tx, ty):
        return np.array([tx, ty])
    if planar.covers(V, ix, iy):
        return np.array(planar.segment_exit(V, (ix, iy), (tx, ty)))
    if full is not None:
        F = _vertices(full)
        if planar.covers(F, ix, iy):
            return np.array(planar.segment_exit(F, (ix, iy), (tx, ty)))
    return np.array(planar.nearest_boundary_point(V, tx, ty))


def arrival_gain(time_left: float, omega0: float, k_max: float) -> float:
    """The gain k [-] of r_cop = r_ic + k (r_ic - r_ic,des) that brings the 3D-LIPM's ICP
    onto r_ic,des in `time_left` [s] with the CoP held still: r_ic(T) = r_cop + (r_ic -
    r_cop) exp(omega0 T) = r_ic,des gives k = 1 / (exp(omega0 T) - 1); at most k_max (Eq. 2's
    k_ic: the gain grows without bound as T -> 0)."""
    e = math.expm1(omega0 * max(time_left, 0.0))
    return k_max if e * k_max <= 1.0 else 1.0 / e


def icp_control_arrival(icp: np.ndarray, desired_icp: np.ndarray, time_left: float, omega0: float,
                        k_max: float, polygon) -> np.ndarray:
    """Desired CoP (2,) [m] on one foot that brings the ICP to `desired_icp` (2,) [m] when the
    swing lands, `time_left` [s] from now: Eq. 2's r_ic + k (r_ic - r_ic,des) with k =
    arrival_gain (in place of the constant k_ic), or, outside `polygon` (the shrunk stance
    foot; convex: a shapely Polygon or vertices), the polygon point nearest to it.

    Why not Eqs. 2 and 4 as printed: while walking the desired ICP is the guide point, 0.3-0.4 m
    ahead of the stance foot. With the ICP inside the foot, Eq. 2's constant gain put the CoP
    on the heel's corner at lift-off; 1 mm further out, Eq. 4 put it near the toe. The ICP
    walks along the inner edge at swing start, the CoP jumped between the two, and on robots
    off their model the ICP ran past the toe and the step could not catch it (the walking
    Monte Carlo's own falls, BUILD_NOTES.md "A single-support CoP timed to the landing").
    This law is continuous in the ICP, inside the foot or out, and asks no more of the CoP than
    the landing's time needs."""
    V = _vertices(polygon)
    k = arrival_gain(time_left, omega0, k_max)
    ix, iy = float(icp[0]), float(icp[1])
    tx, ty = ix + k * (ix - float(desired_icp[0])), iy + k * (iy - float(desired_icp[1]))
    if planar.covers(V, tx, ty):
        return np.array([tx, ty])
    return np.array(planar.nearest_boundary_point(V, tx, ty))


#: What icp_control_outside does when the control line misses the foot: the foot vertex
#: nearest to L_c (the paper's) or the foot point nearest to the ICP.
OUTSIDE_FALLBACKS = ("line_vertex", "nearest_to_icp")


def icp_control_outside(icp: np.ndarray, guide_from: np.ndarray, guide_to: np.ndarray,
                        k_guide: float, foot, fallback: str = "line_vertex") -> np.ndarray:
    """Desired CoP (2,) [m] for an ICP outside the stance foot (Eqs. 3-4, Fig. 11).

    The guide line L_g runs from `guide_from` (the stance foot's contact reference point)
    through `guide_to` (the planned footstep's reference point, moved by Eq. 3's offsets).
    The control line L_c is parallel to it, on the ICP's side, at k_guide times the ICP's
    distance from L_g (Eq. 4; k_guide > 1 steers the ICP back onto L_g). The CoP is the
    intersection of L_c with the (convex) foot polygon closest to the ICP, else (`fallback`
    'line_vertex') the foot vertex closest to L_c, or ('nearest_to_icp') the foot point
    closest to the ICP. After a sideways push while walking L_c misses the foot (the ICP
    ~0.1 m off a guide line that slants across the foot) and the vertex nearest to it is
    the heel's inner corner: the CoP jumped 20 cm back within 20 ms, the stance knee's
    torque doubled past its SEA's limit and the foot tipped (BUILD_NOTES.md, "Push recovery
    while walking"). The point nearest to the ICP pushes it straight out, no faster than
    the foot must.
    """
    V = _vertices(foot)
    ix, iy = float(icp[0]), float(icp[1])
    gx, gy = float(guide_from[0]), float(guide_from[1])
    dx, dy = float(guide_to[0]) - gx, float(guide_to[1]) - gy
    norm = math.hypot(dx, dy)
    if norm < 1e-9:
        dx, dy = ix - gx, iy - gy
        norm = math.hypot(dx, dy)
    dx, dy = dx / norm, dy / norm
    nx, ny = -dy, dx  # left normal of L_g
    offset = k_guide * (nx * (ix - gx) + ny * (iy - gy))
    base = (gx + offset * nx, gy + offset * ny)
    chord = planar.line_chord(V, base, (dx, dy))
    if chord is None:
        if fallback == "nearest_to_icp":
            return np.array(planar.nearest_boundary_point(V, ix, iy))
        return np.array(planar.nearest_vertex_to_line(V, base, (nx, ny)))
    ends = [(base[0] + s * dx, base[1] + s * dy) for s in chord]
    return np.array(min(ends, key=lambda p: (p[0] - ix) ** 2 + (p[1] - iy) ** 2))


# ------------------------------------------------------------ 4.5.4 virtual toe points
@dataclass
class VirtualToePoints:
    """VTPs (2, 2) [m] and leg support fractions (2,) for legs 0 (left) and 1 (right)."""

    points: np.ndarray
    fractions: np.ndarray


def _chord_midpoint(V: Vertices, point: Point2, direction: Point2) -> Point2:
    """The midpoint of the chord of convex V on the line through `point` along unit
    `direction`; the vertex nearest to the line if it misses V."""
    chord = planar.line_chord(V, point, direction)
    if chord is None:  # the line misses this foot: take the foot point nearest to it
        return planar.nearest_vertex_to_line(V, point, (-direction[1], direction[0]))
    s = 0.5 * (chord[0] + chord[1])
    return (point[0] + s * direction[0], point[1] + s * direction[1])


def _connecting_edges(V0: Vertices, V1: Vertices, hull: Vertices | None = None
                      ) -> list[tuple[Point2, Point2]]:
    hull = hull or planar.convex_hull(V0 + V1)
    # planar.covers(V0, x, y, tol=1e-9) for each hull vertex, with V0's edges and their
    # tolerances worked out once instead of once per vertex (the same operations).
    edges = []
    for (ax, ay), (bx, by) in zip(V0, V0[1:] + V0[:1]):
        ex, ey = bx - ax, by - ay
        edges.append((ax, ay, ex, ey, -1e-9 * math.hypot(ex, ey)))
    on0 = []
    for x, y in hull:
        inside = True
        for ax, ay, ex, ey, limit in edges:
            if ex * (y - ay) - ey * (x - ax) < limit:
                inside = False
                break
        on0.append(inside)
    n = len(hull)
    return [(hull[i], hull[(i + 1) % n]) for i in range(n) if on0[i] != on0[(i + 1) % n]]


def connecting_edges(foot0, foot1) -> list[tuple[np.ndarray, np.ndarray]]:
    """The edges of the double-support polygon (convex hull of both feet) that join a vertex
    of one foot to a vertex of the other: L1 and L2 of Fig. 12 (counter-clockwise)."""
    return [(np.array(a), np.array(b)) for a, b in _connecting_edges(_vertices(foot0), _vertices(foot1))]


def virtual_toe_points(cop: np.ndarray, foot0, foot1, hull: Vertices | None = None) -> VirtualToePoints:
    """Double-support VTPs and leg support fractions (Sec. 4.5.4, Fig. 12, Eq. 5).

    L_vtp passes through the desired CoP and the intersection of the connecting edges L1, L2
    (parallel to them when they are parallel); each VTP is the midpoint of L_vtp's chord
    through that foot; w_i = |r_cop - r_vtp,1-i| / |r_vtp,0 - r_vtp,1|. A CoP beyond a foot's
    chord midpoint (on the outside of that foot) becomes that foot's VTP with fraction 1.
    Feet that touch or overlap have no two connecting edges; L_vtp then runs through the CoP
    along the line joining the feet's centroids. Feet: convex polygons (shapely or vertices);
    `hull`: their convex hull if the caller has it already (CCW vertices). `cop` must lie in
    that hull (icp_control_* put it there): outside it L_vtp may miss both feet.
    """
    V0, V1 = _vertices(foot0), _vertices(foot1)
    cx, cy = float(cop[0]), float(cop[1])
    edges = _connecting_edges(V0, V1, hull)
    if len(edges) != 2:
        (c0x, c0y), (c1x, c1y) = _centroid(V0), _centroid(V1)
        jx, jy = c1x - c0x, c1y - c0y
        if math.hypot(jx, jy) <= 1e-9:
            jx, jy = 0.0, 1.0
        edges = [((cx, cy), (cx + jx, cy + jy))] * 2   # "parallel edges" along the joint
    ((a1x, a1y), (b1x, b1y)), ((a2x, a2y), (b2x, b2y)) = edges
    d1x, d1y, d2x, d2y = b1x - a1x, b1y - a1y, b2x - a2x, b2y - a2y
    n1 = math.hypot(d1x, d1y)
    cross = d1x * d2y - d1y * d2x
    if abs(cross) < 1e-9 * n1 * math.hypot(d2x, d2y):
        ux, uy = d1x / n1, d1y / n1
    else:
        t = ((a2x - a1x) * d2y - (a2y - a1y) * d2x) / cross
        ux, uy = cx - (a1x + t * d1x), cy - (a1y + t * d1y)
        norm = math.hypot(ux, uy)
        ux, uy = (d1x / n1, d1y / n1) if norm < 1e-12 else (ux / norm, uy / norm)
    m0 = _chord_midpoint(V0, (cx, cy), (ux, uy))
    m1 = _chord_midpoint(V1, (cx, cy), (ux, uy))
    s0 = (m0[0] - cx) * ux + (m0[1] - cy) * uy
    s1 = (m1[0] - cx) * ux + (m1[1] - cy) * uy
    if s0 > s1:  # orient the line from foot 0 to foot 1 (the CoP is at s = 0)
        s0, s1 = -s0, -s1
    if 0.0 <= s0:
        return VirtualToePoints(np.array([(cx, cy), m1]), np.array([1.0, 0.0]))
    if 0.0 >= s1:
        return VirtualToePoints(np.array([m0, (cx, cy)]), np.array([0.0, 1.0]))
    span = math.hypot(m0[0] - m1[0], m0[1] - m1[1])
    w0 = math.hypot(cx - m1[0], cy - m1[1]) / span
    return VirtualToePoints(np.array([m0, m1]), np.array([w0, 1.0 - w0]))


def _centroid(V: Vertices) -> Point2:
    """Area centroid of a simple polygon."""
    a = cx = cy = 0.0
    n = len(V)
    for i in range(n):
        (x0, y0), (x1, y1) = V[i], V[(i + 1) % n]
        c = x0 * y1 - x1 * y0
        a += c
        cx += (x0 + x1) * c
        cy += (y0 + y1) * c
    return cx / (3.0 * a), cy / (3.0 * a)


# ------------------------------------------------------ 4.5.5 virtual support actuators
def vtp_jacobian(p_vtp: np.ndarray, R_foot: np.ndarray, p_body: np.ndarray) -> np.ndarray:
    """J_vtp (6, 2): the spatial velocity [w; v] (world, about the body origin p_body) that the
    two virtual pin joints at p_vtp (axes: the foot frame's x and y, R_foot world-from-foot)
    produce per unit joint rate. Its transpose maps a wrench on the body to the virtual
    joints' torques (Eq. 8)."""
    r = [float(p_body[k]) - float(p_vtp[k]) for k in range(3)]
    J = np.zeros((6, 2))
    for k in range(2):
        ax, ay, az = (float(R_foot[i, k]) for i in range(3))
        J[:, k] = (ax, ay, az, ay * r[2] - az * r[1], az * r[0] - ax * r[2], ax * r[1] - ay * r[0])
    return J


def leg_wrench(fz: float, torque: np.ndarray, J_vtp: np.ndarray) -> np.ndarray:
    """The full wrench [tau; f] (6, world) one leg exerts on the body (Eqs. 7-10): given its
    share f_z,i and tau_i, f_x,i and f_y,i make the virtual pin joints' torques zero,
    tau_vtp = J_vtp^T W = J_2x2^T (f_x, f_y) + J_4x2^T (f_z, tau) = 0 (J_4x2 per the erratum).
    The 2x2 solve is Cramer's rule on floats (numpy's solve costs ~8 us a call here)."""
    J = J_vtp.tolist()
    tx, ty, tz = (float(t) for t in torque)
    fz = float(fz)
    # Row k of J_2x2^T is (J[3][k], J[4][k]); the right-hand side is J_4x2^T (f_z, tau).
    b0 = J[5][0] * fz + J[0][0] * tx + J[1][0] * ty + J[2][0] * tz
    b1 = J[5][1] * fz + J[0][1] * tx + J[1][1] * ty + J[2][1] * tz
    a, b, c, d = J[3][0], J[4][0], J[3][1], J[4][1]
    det = a * d - b * c
    fx = -(b0 * d - b * b1) / det
    fy = -(a * b1 - c * b0) / det
    return np.array([tx, ty, tz, fx, fy, fz])


def leg_wrench_at(fz: float, torque, R_foot: np.ndarray, p_vtp, p_body) -> np.ndarray:
    """leg_wrench(fz, torque, vtp_jacobian(p_vtp, R_foot, p_body)) in one pass on floats
    (the stance controller's per-leg call; the two above stay as the paper's steps)."""
    tx, ty, tz = (float(t) for t in torque)
    return np.array(_leg_wrench(float(fz), tx, ty, tz, R_foot.tolist(), [float(x) for x in p_vtp],
                                [float(x) for x in p_body]))


def _leg_wrench(fz: float, tx: float, ty: float, tz: float, R: list, p_vtp, p_body) -> tuple:
    """leg_wrench_at on floats: R world-from-foot as nested lists, p_vtp and p_body float
    triples; the wrench as a 6-tuple."""
    r0, r1, r2 = p_body[0] - p_vtp[0], p_body[1] - p_vtp[1], p_body[2] - p_vtp[2]
    (ax0, ax1, _), (ay0, ay1, _), (az0, az1, _) = R
    # Virtual pin joint k's axis is foot frame axis k (column k of R). Its J_vtp column is
    # [axis; axis x r]; rows 3, 4 multiply f_x, f_y; 5, 0-2 f_z and tau.
    a, b = ay0 * r2 - az0 * r1, az0 * r0 - ax0 * r2
    b0 = (ax0 * r1 - ay0 * r0) * fz + ax0 * tx + ay0 * ty + az0 * tz
    c, d = ay1 * r2 - az1 * r1, az1 * r0 - ax1 * r2
    b1 = (ax1 * r1 - ay1 * r0) * fz + ax1 * tx + ay1 * ty + az1 * tz
    # J_2x2^T f = -J_4x2^T (f_z, tau): a f_x + b f_y = -b0, c f_x + d f_y = -b1 (Cramer).
    det = a * d - b * c
    return (tx, ty, tz, -(b0 * d - b * b1) / det, -(a * b1 - c * b0) / det, fz)


def flat_foot_torque(R_foot: np.ndarray, w_foot, kp: float, kd: float) -> np.ndarray:
    """Torque [N m] (3, world) on a foot that turns its sole toward flat on the ground: PD
    on the tilt of the foot's z axis from the world's (the rotation vector z_foot x z_world
    with its angle, roll and pitch together; yaw is left alone) and on the foot's angular
    velocity w_foot [rad/s] (world) without its vertical part; kp [N m/rad], kd [N m s/rad].
    """
    zx, zy, zz = float(R_foot[0, 2]), float(R_foot[1, 2]), float(R_foot[2, 2])
    # z_foot x (0, 0, 1) = (zy, -zx, 0); its norm is sin(angle).
    s = math.hypot(zx, zy)
    k = math.atan2(s, zz) / s if s > 1e-12 else 1.0
    wx, wy = float(w_foot[0]), float(w_foot[1])
    return np.array([kp * k * zy - kd * wx, -kp * k * zx - kd * wy, 0.0])


#: The effective friction coefficient for sole_yaw_arm (StanceParams.single_support_yaw_friction
#: of both tasks): below the ground's 0.9 because the measured CoP sits about 1 cm further into
#: a corner than the desired one (arm 4.5 -> 2.7 cm) and the swing leg adds its own yaw; the
#: stance foot spun at the friction limit itself (walk.yaml, noise seed 101; BUILD_NOTES.md).
SOLE_YAW_FRICTION = 0.35
#: How far the measured CoP sits beyond the desired one toward the sole's corner [m], for
#: rigid_sole_yaw_arm (StanceParams.sole_cop_error of the walking task): about 1 cm where the
#: stance foot spun (BUILD_NOTES.md, "The yaw moment about the CoP on a rigid sole").
SOLE_COP_ERROR = 0.01


def sole_yaw_arm(u: float, v: float, length: float = SOLE_X[1] - SOLE_X[0],
                 width: float = 2.0 * SOLE_HALF_WIDTH) -> float:
    """The yaw friction arm [m] of a rectangular sole on its four corner contacts with the CoP
    at (u, v) [m] from the sole's centre along its length and width (the foot frame's x, y):
    sum_i w_i |c_i - CoP| over the corners c_i, with the normal force shared bilinearly
    (w_i >= 0, sum 1, centroid at the CoP). The sole can hold a yaw torque of about
    mu f_z times this about the CoP before it slides. At the centre it is the half diagonal
    (0.123 m on M2V2's 0.22 x 0.11 m sole); it falls to 0 at a corner, where one contact carries
    the whole load and holds no yaw at all. A CoP outside the sole is taken at the nearest
    point of the sole."""
    a, b = 0.5 * length, 0.5 * width
    s = min(max((u + a) / length, 0.0), 1.0)      # 0 at the heel, 1 at the toe
    r = min(max((v + b) / width, 0.0), 1.0)       # 0 at the right edge, 1 at the left
    x, y = -a + s * length, -b + r * width
    arm = 0.0
    for cx, wx in ((-a, 1.0 - s), (a, s)):
        for cy, wy in ((-b, 1.0 - r), (b, r)):
            arm += wx * wy * math.hypot(cx - x, cy - y)
    return arm


def rigid_sole_yaw_arm(u: float, v: float, cop_error: float = 0.0, length: float = SOLE_X[1] - SOLE_X[0],
                       width: float = 2.0 * SOLE_HALF_WIDTH) -> float:
    """The yaw friction arm [m] of a rigid rectangular sole on four equal corner springs with
    the CoP at (u, v) [m] from the sole's centre (the foot frame's x, y), moved cop_error [m]
    further toward its corner along both axes: sum_i w_i |c_i - CoP| as in sole_yaw_arm, but
    with the shares of a rigid plate, w_i = 1/4 + u x_i / (4 a^2) + v y_i / (4 b^2) (a, b the
    half length and width), linear in the corners' coordinates. Once the far corner's share
    would be negative (|u|/a + |v|/b > 1) it lifts and the other three carry the CoP by its
    barycentric coordinates. Against sole_yaw_arm's bilinear shares it holds more inside the
    sole and less near a corner, where the three-contact plate loads the near corner sooner;
    cop_error is where the measured CoP sits against the desired one (about 1 cm toward the
    corner on M2V2; BUILD_NOTES.md, "The yaw moment about the CoP on a rigid sole"). The
    centre's arm is the half diagonal; a corner's is 0. A CoP outside the sole is taken at
    the nearest point of the sole."""
    a, b = 0.5 * length, 0.5 * width
    # The arm is the same in every quadrant: work in the first, where the near corner is (a, b).
    x = min(abs(u) + cop_error, a)
    y = min(abs(v) + cop_error, b)
    if x / a + y / b <= 1.0:
        shares = ((0.25 * (1.0 + x / a + y / b), a, b), (0.25 * (1.0 + x / a - y / b), a, -b),
                  (0.25 * (1.0 - x / a + y / b), -a, b), (0.25 * (1.0 - x / a - y / b), -a, -b))
    else:
        w_side, w_end = 0.5 * (1.0 - y / b), 0.5 * (1.0 - x / a)
        shares = ((1.0 - w_side - w_end, a, b), (w_side, a, -b), (w_end, -a, b))
    return sum(w * math.hypot(cx - x, cy - y) for w, cx, cy in shares)


#: The sole yaw capacities of StanceParams.sole_yaw_capacity: the arm at the CoP.
SOLE_YAW_CAPACITIES = ("bilinear", "rigid")


def cop_in_sole(cop, sole_reference, R_foot: np.ndarray) -> tuple[float, float]:
    """The CoP (2,) [m, world] in the sole's frame: (u, v) [m] from its reference point (3,)
    [m, world], the sole centroid, along the foot's x and y (R_foot world-from-foot)."""
    return _cop_in_sole(float(cop[0]), float(cop[1]), float(sole_reference[0]), float(sole_reference[1]),
                        R_foot.tolist())


def _cop_in_sole(x: float, y: float, ref_x: float, ref_y: float, R: list) -> tuple[float, float]:
    """cop_in_sole on floats, R as nested lists."""
    dx, dy = x - ref_x, y - ref_y
    return R[0][0] * dx + R[1][0] * dy, R[0][1] * dx + R[1][1] * dy


def single_support_yaw_limit(fz: float, fixed_arm: float, friction: float, cop, sole_reference,
                             R_foot: np.ndarray, capacity: str = "bilinear", cop_error: float = 0.0) -> float:
    """The largest yaw torque [N m] asked of one stance foot: fixed_arm [m] x f_z [N], and,
    when friction > 0, also friction x the sole's arm at the CoP (2,) [m, world] x f_z, the
    CoP taken into the sole's frame from its reference point (3,) [m, world] and
    world-from-foot rotation R_foot (StanceParams.single_support_yaw_arm / _friction). The arm
    is sole_yaw_arm's ('bilinear') or rigid_sole_yaw_arm's with cop_error [m] ('rigid')."""
    return _yaw_limit(float(fz), fixed_arm, friction, float(cop[0]), float(cop[1]), float(sole_reference[0]),
                      float(sole_reference[1]), R_foot.tolist(), capacity, cop_error)


def _yaw_limit(fz: float, fixed_arm: float, friction: float, x: float, y: float, ref_x: float, ref_y: float,
               R: list, capacity: str, cop_error: float) -> float:
    """single_support_yaw_limit on floats: the CoP (x, y), the sole reference (ref_x, ref_y),
    R as nested lists."""
    fz = max(fz, 0.0)
    limit = fixed_arm * fz
    if friction > 0.0:
        u, v = _cop_in_sole(x, y, ref_x, ref_y, R)
        arm = rigid_sole_yaw_arm(u, v, cop_error) if capacity == "rigid" else sole_yaw_arm(u, v)
        limit = min(limit, friction * arm * fz)
    return limit


def sole_yaw_moment(fz: float, torque, R_foot: np.ndarray, cop, p_body) -> float:
    """The yaw moment [N m] one stance sole must hold: the leg wrench of Eqs. 7-10 for f_z [N]
    and the body torque `torque` (3) [N m, world] with the CoP (3,) [m, world] as its VTP
    (leg_wrench_at; R_foot world-from-foot, p_body (3,) [m] the body origin), taken about
    the vertical through the CoP: tau_z + ((p_body - cop) x f)_z. The horizontal force f,
    which the roll and pitch torques set, adds its moment to the body's yaw torque; the
    single-support yaw limit holds tau_z alone (BUILD_NOTES.md, "The step on its own side;
    the yaw moment about the CoP")."""
    tx, ty, tz = (float(t) for t in torque)
    return _sole_yaw_moment(float(fz), tx, ty, tz, R_foot.tolist(), [float(c) for c in cop],
                            [float(x) for x in p_body])


def _sole_yaw_moment(fz: float, tx: float, ty: float, tz: float, R: list, cop, p_body) -> float:
    """sole_yaw_moment on floats: R as nested lists, cop and p_body float triples."""
    _, _, wz, fx, fy, _ = _leg_wrench(fz, tx, ty, tz, R, cop, p_body)
    rx, ry = p_body[0] - cop[0], p_body[1] - cop[1]
    return wz + rx * fy - ry * fx


def yaw_torque_held_at_cop(fz: float, torque, R_foot: np.ndarray, cop, p_body, limit: float) -> float:
    """The body yaw torque tau_z [N m] that keeps the sole's yaw moment about the CoP
    (sole_yaw_moment, same arguments) within +-limit [N m]: torque's own tau_z when the
    moment is within it, else the tau_z that puts the moment at the limit. The moment is
    affine in tau_z (Eqs. 7-10 are linear in the torque), so two evaluations give it exactly.
    """
    tx, ty, tz = (float(t) for t in torque)
    return _yaw_held_at_cop(float(fz), tx, ty, tz, R_foot.tolist(), [float(c) for c in cop],
                            [float(x) for x in p_body], limit)


def _yaw_held_at_cop(fz: float, tx: float, ty: float, tz: float, R: list, cop, p_body, limit: float) -> float:
    """yaw_torque_held_at_cop on floats: R as nested lists, cop and p_body float triples."""
    moment = _sole_yaw_moment(fz, tx, ty, tz, R, cop, p_body)
    held = min(max(moment, -limit), limit)
    if held == moment:
        return tz
    m0 = _sole_yaw_moment(fz, tx, ty, 0.0, R, cop, p_body)
    slope = _sole_yaw_moment(fz, tx, ty, 1.0, R, cop, p_body) - m0
    return (held - m0) / slope


@dataclass
class StanceParams:
    """Stance sub-controller gains (Sec. 4.5). Our values; the paper gives none.

    k_ic: Eq. 2's ICP gain; k_guide: Eq. 4's gain (> 1); polygon_shrink [m]: margin of the
    support polygon used for the CoP (the paper's note); weight_overcompensation: double
    support f_z factor; height_kp [N/m], height_kd [N s/m]: added height PD on the pelvis;
    orientation_kp / _kd (roll, pitch, yaw) [N m/rad], [N m s/rad].
    leg_gravity_compensation: add to each stance leg the torques that would hold its links up
    from the pelvis (minus Drake's gravity generalized forces). f_z (Sec. 4.5.1: the whole
    robot in double support; body and stance leg plus W_comp in single support) then carries
    the legs' weight down through the VTPs like the body's, which is exactly what the
    Jacobian-transpose statics assume. Without it (the paper) the massless-leg statics leave
    the legs' weight to the over-compensation of f_z; we measured the knees then snap
    straight and the height limit-cycles (BUILD_NOTES.md).
    outside_fallback: icp_control_outside's rule when Eq. 4's control line misses the foot
    ('line_vertex', the paper's, or 'nearest_to_icp').
    double_support_edge_exit: in double support, an ICP between the shrunk and the full support
    polygon gets the CoP where Eq. 2's line leaves the full polygon (icp_control_inside's
    `full`) instead of the shrunk polygon's point nearest to the tentative CoP.
    single_support_yaw_arm [m]: on one foot the yaw torque is limited to this times f_z, about
    what the sole's friction can hold (mu ~0.9 over a ~3 cm mean radius): asking more only
    spins the stance foot, which also ruins the leg-kinematics estimate.
    single_support_yaw_friction [-]: when above 0, on one foot the yaw torque is further
    limited to this times sole_yaw_arm at the desired CoP times f_z: what the sole holds where
    the CoP actually is. A fixed arm holds at the sole's middle but not near a corner, where
    Eq. 2 puts the CoP when the desired ICP runs ahead at swing start: there the stance foot
    spun about the heel corner under the fixed limit (BUILD_NOTES.md, "Walking on flat
    ground"). Both tasks set SOLE_YAW_FRICTION; 0 (the default, the ZMP baseline's): off.
    flat_foot_fraction [-], flat_foot_kp [N m/rad], flat_foot_kd [N m s/rad]: in double
    support, a stance leg whose support fraction is below flat_foot_fraction also gets ankle
    torques that turn its sole flat (flat_foot_torque), scaled by 1 - fraction /
    flat_foot_fraction (full on an unloaded foot, none at the threshold). Its Eq. 6-11
    ankle torques are those of a leg that carries next to nothing, so nothing else holds
    the foot: the rear foot of the wide stance after a sideways recovery step rolled onto
    its edge and rose (BUILD_NOTES.md, "Push recovery while walking"). 0 gains: off (the
    paper's).
    sole_yaw_capacity: the sole's arm in single_support_yaw_friction's limit: 'bilinear'
    (sole_yaw_arm, the default) or 'rigid' (rigid_sole_yaw_arm with sole_cop_error [m], the
    measured CoP's offset toward the corner). yaw_limit_about_cop: hold the sole's yaw moment
    about the CoP (sole_yaw_moment: tau_z and the moment of the leg's horizontal force) to the
    limit by setting tau_z (yaw_torque_held_at_cop), not tau_z alone (False: tau_z alone).
    After a push the roll and pitch torques' horizontal force at a toe CoP added 2-8 N m the
    limit did not see and the stance foot spun about its corner (BUILD_NOTES.md, "The yaw
    moment about the CoP on a rigid sole").
    single_support_arrival: on one foot, while the swing controller says when the step lands
    (the `time_to_touchdown` input), the CoP is icp_control_arrival's, Eq. 2 with the gain that
    brings the ICP to the desired ICP at the landing, in place of Eqs. 2 and 4 (False: the
    paper's; walking sets it).
    """

    k_ic: float = 1.5
    k_guide: float = 2.0
    polygon_shrink: float = 0.015
    weight_overcompensation: float = 1.0
    height_kp: float = 1500.0
    height_kd: float = 300.0
    orientation_kp: list[float] = field(default_factory=lambda: [400.0, 400.0, 150.0])
    orientation_kd: list[float] = field(default_factory=lambda: [40.0, 40.0, 15.0])
    leg_gravity_compensation: bool = True
    single_support_yaw_arm: float = 0.025
    single_support_yaw_friction: float = 0.0
    sole_yaw_capacity: str = "bilinear"
    sole_cop_error: float = 0.0
    yaw_limit_about_cop: bool = False
    outside_fallback: str = "line_vertex"
    double_support_edge_exit: bool = False
    flat_foot_fraction: float = 0.0
    flat_foot_kp: float = 0.0
    flat_foot_kd: float = 0.0
    single_support_arrival: bool = False

    def validate(self, where: str = "stance") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "k_ic", self.k_ic)
        check.number(where, "k_guide", self.k_guide, lo=1.0, lo_open=True)
        check.nonnegative(where, "polygon_shrink", self.polygon_shrink)
        check.positive(where, "weight_overcompensation", self.weight_overcompensation)
        check.nonnegative(where, "height_kp", self.height_kp)
        check.nonnegative(where, "height_kd", self.height_kd)
        check.vector(where, "orientation_kp", self.orientation_kp, 3, lo=0.0)
        check.vector(where, "orientation_kd", self.orientation_kd, 3, lo=0.0)
        check.nonnegative(where, "single_support_yaw_arm", self.single_support_yaw_arm)
        check.nonnegative(where, "single_support_yaw_friction", self.single_support_yaw_friction)
        check.choice(where, "outside_fallback", self.outside_fallback, OUTSIDE_FALLBACKS)
        check.choice(where, "sole_yaw_capacity", self.sole_yaw_capacity, SOLE_YAW_CAPACITIES)
        check.nonnegative(where, "sole_cop_error", self.sole_cop_error)
        if not isinstance(self.yaw_limit_about_cop, bool):
            raise ValueError(f"{where}.yaw_limit_about_cop: expected true or false, "
                             f"got {self.yaw_limit_about_cop!r}")
        if not isinstance(self.single_support_arrival, bool):
            raise ValueError(f"{where}.single_support_arrival: expected true or false, "
                             f"got {self.single_support_arrival!r}")
        check.number(where, "flat_foot_fraction", self.flat_foot_fraction, lo=0.0, hi=1.0)
        check.nonnegative(where, "flat_foot_kp", self.flat_foot_kp)
        check.nonnegative(where, "flat_foot_kd", self.flat_foot_kd)


def stance_yaw_limit(p: StanceParams, fz: float, cop, sole_reference, R_foot: np.ndarray) -> float:
    """single_support_yaw_limit [N m] with p's fixed arm, friction, capacity and CoP error:
    what the stance controller holds one foot's yaw to (and what log_timeline.py prints)."""
    return single_support_yaw_limit(fz, p.single_support_yaw_arm, p.single_support_yaw_friction, cop,
                                    sole_reference, R_foot, p.sole_yaw_capacity, p.sole_cop_error)


def single_support_yaw_torque(p: StanceParams, fz: float, torque, R_foot: np.ndarray, cop, sole_reference,
                              p_body) -> float:
    """The body yaw torque tau_z [N m] one stance foot is asked for, given the body torque
    `torque` (3) [N m, world] the orientation PD and W_comp ask, the CoP (3,) [m, world, on the
    sole] and the sole's reference point (3,) [m]: held to stance_yaw_limit, as tau_z alone or,
    with p.yaw_limit_about_cop, as the whole moment about the CoP (yaw_torque_held_at_cop).
    The stance controller's own rule, _single_support_yaw_torque, on these arguments as floats."""
    tx, ty, tz = (float(t) for t in torque)
    return _single_support_yaw_torque(p, float(fz), tx, ty, tz, R_foot.tolist(), [float(c) for c in cop],
                                      [float(c) for c in sole_reference], [float(x) for x in p_body])


def _single_support_yaw_torque(p: StanceParams, fz: float, tx: float, ty: float, tz: float, R: list, cop,
                               sole_reference, p_body) -> float:
    """single_support_yaw_torque on floats: the torque as (tx, ty, tz), R as nested lists,
    cop, sole_reference and p_body float triples (the stance controller's per-tick call)."""
    limit = _yaw_limit(fz, p.single_support_yaw_arm, p.single_support_yaw_friction, cop[0], cop[1],
                       sole_reference[0], sole_reference[1], R, p.sole_yaw_capacity, p.sole_cop_error)
    if p.yaw_limit_about_cop:
        return _yaw_held_at_cop(fz, tx, ty, tz, R, cop, p_body, limit)
    return min(max(tz, -limit), limit)


@dataclass
class StanceOutput:
    """One tick's result (the cache entry): torques (12) and what Fig. 9 passes around."""

    torque: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    cop: np.ndarray = field(default_factory=lambda: np.zeros(2))
    vtp: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    fractions: np.ndarray = field(default_factory=lambda: np.zeros(2))
    fz: float = 0.0
    body_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))


_SIDES = tuple(Side)   # (iterating the enum class itself costs ~1 us a time)
_NONE = np.empty(0)
_ZERO3 = np.zeros(3)   # read only (double support's W_comp torque)


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """`indices` as a slice if they run contiguously upward, else themselves."""
    first = int(indices[0])
    if np.array_equal(indices, np.arange(first, first + len(indices))):
        return slice(first, first + len(indices))
    return indices


class StanceController(LeafSystem):
    """Virtual model control of the stance leg(s) (Sec. 4.5, Fig. 9).

    Inputs: `estimated_state` ([q; v]); `feet` (abstract FeetState from SupportGeometry);
      `legs_in_stance` (2: left, right, > 0.5 = stance); `icp` (2) [m]; `desired_icp` (2) [m];
      `guide_point` (2) [m]: the planned step's guide point (Eq. 3), used when the ICP is
      outside the stance foot (NaN: guide toward the ICP); `w_comp` (6, [tau; f] world, on
      the body at the pelvis origin, from the swing sub-controller; zero in double support);
      `desired_pelvis_rpy` (3) [rad], in double support with the yaw relative to the feet's
      mean heading; `desired_pelvis_height` (1) [m]; optional `hold_unloaded_feet` (1: > 0.5
      holds an unloaded stance foot flat in double support, StanceParams.flat_foot_*;
      unconnected: always, when those gains are set); optional `time_to_touchdown` (1) [s]: the
      swing controller's, when the step lands (NaN or unconnected: Eqs. 2 and 4), read with
      StanceParams.single_support_arrival and `omega0` [1/s] (the 3D-LIPM's, the capture
      region's).
    Outputs: `stance_torque` (12) [N m], zero on swing-leg joints; for logging `desired_cop`
      (2), `virtual_toe_points` (4), `leg_support_fractions` (2), `fz` (1) [N], `body_torque` (3).
    """

    def __init__(self, plant: MultibodyPlant, params: StanceParams = StanceParams(), omega0: float = math.nan):
        super().__init__()
        params.validate()
        if params.single_support_arrival and not (math.isfinite(omega0) and omega0 > 0.0):
            raise ValueError(f"StanceController: single_support_arrival needs the 3D-LIPM's omega0 > 0, got {omega0!r}")
        self._omega0 = omega0
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._params = params
        self._pelvis_body = plant.GetBodyByName(PELVIS)
        self._pelvis = self._pelvis_body.body_frame()
        self._feet = [plant.GetBodyByName(FOOT_BODIES[s]).body_frame() for s in Side]
        instance = self._pelvis_body.model_instance()
        iv = joint_velocity_indices(plant, instance)
        # As slices where they run contiguously (they do in M2V2's layout): a view, where
        # fancy indexing copies.
        self._leg_v = [_as_slice(iv[:len(LEG_JOINTS)]), _as_slice(iv[len(LEG_JOINTS):])]
        ctx = self._context
        total = plant.CalcTotalMass(ctx)
        # One leg's links (the legs mirror each other, so either side's).
        leg = sum(plant.GetJointByName(f"{Side.LEFT.prefix}_{j}").child_body().get_mass(ctx) for j in LEG_JOINTS)
        self._weight_double = total * GRAVITY
        self._weight_single = (total - leg) * GRAVITY  # body and stance leg (Sec. 4.5.1)
        self._kp_list = np.asarray(params.orientation_kp, dtype=float).tolist()
        self._kd_list = np.asarray(params.orientation_kd, dtype=float).tolist()
        self._origin = np.zeros(3)
        self._world = plant.world_frame()
        self._nq = plant.num_positions()
        # The pelvis's spatial velocity in world is the floating joint's generalized velocity
        # [w; v] (both in world, about the pelvis origin) to the bit: read from the state, it
        # saves the plant's velocity kinematics of every body (~9 us a tick). Any other base
        # falls back to the plant's.
        self._v_pelvis = (self._pelvis_body.floating_velocities_start_in_v()
                          if self._pelvis_body.is_floating_base_body() else None)

        self._zero_hold = np.zeros(plant.num_velocities())

        # Port handles kept: no lookups by name per tick.
        self._state = self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        self._feet_in = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._stance_in = self.DeclareVectorInputPort("legs_in_stance", 2)
        self._icp = self.DeclareVectorInputPort("icp", 2)
        self._desired_icp = self.DeclareVectorInputPort("desired_icp", 2)
        self._guide = self.DeclareVectorInputPort("guide_point", 2)
        self._w_comp = self.DeclareVectorInputPort("w_comp", 6)
        self._rpy = self.DeclareVectorInputPort("desired_pelvis_rpy", 3)
        self._height = self.DeclareVectorInputPort("desired_pelvis_height", 1)
        # Optional: when to hold an unloaded stance foot flat (walking: after a recovery step).
        self._hold_flat = self.DeclareVectorInputPort("hold_unloaded_feet", 1)
        # Optional: when the swing lands (walking's single-support CoP, single_support_arrival).
        self._touchdown = self.DeclareVectorInputPort("time_to_touchdown", 1)
        self._cache = self.DeclareCacheEntry(
            "stance_output", ValueProducer(allocate=lambda: AbstractValue.Make(StanceOutput()),
                                           calc=self._calc),
            {self.all_input_ports_ticket()})
        out = lambda f: (lambda c, o: o.SetFromVector(f(self._cache.Eval(c))))  # noqa: E731
        # Each output depends on the cache entry alone (not on every source, Drake's default):
        # fewer invalidations to propagate each tick.
        only = {self._cache.ticket()}
        self.DeclareVectorOutputPort("stance_torque", NUM_JOINTS, out(lambda r: r.torque), only)
        self.DeclareVectorOutputPort("desired_cop", 2, out(lambda r: r.cop), only)
        self.DeclareVectorOutputPort("virtual_toe_points", 4, out(lambda r: r.vtp.reshape(4)), only)
        self.DeclareVectorOutputPort("leg_support_fractions", 2, out(lambda r: r.fractions), only)
        # (a scalar set by index: a one-element list costs ~0.6 us more to convert)
        self.DeclareVectorOutputPort("fz", 1, lambda c, o: o.SetAtIndex(0, self._cache.Eval(c).fz), only)
        self.DeclareVectorOutputPort("body_torque", 3, out(lambda r: r.body_torque), only)

    def _time_to_touchdown(self, context) -> float:
        """The `time_to_touchdown` input [s] when single_support_arrival reads it, else NaN."""
        if not self._params.single_support_arrival or not self._touchdown.HasValue(context):
            return math.nan
        return float(self._touchdown.Eval(context)[0])

    def _calc(self, context, value):
        p = self._params
        plant, ctx = self._plant, self._context
        feet = self._feet_in.Eval(context)
        in_stance = self._stance_in.Eval(context).tolist()
        legs = [side for side in (0, 1) if in_stance[side] > 0.5]
        if not legs:
            value.set_value(StanceOutput())
            return
        # Filled in below (no default arrays made only to be replaced).
        result = StanceOutput(_NONE, _NONE, _NONE, _NONE, 0.0, _NONE)
        x = self._state.Eval(context)   # once: read again below for the joint rates
        plant.SetPositionsAndVelocities(ctx, x)
        icp = self._icp.Eval(context)
        w_comp = self._w_comp.Eval(context)
        # One pybind call for R and p (GetAsMatrix34's [:, :3] has rotation().matrix()'s
        # values and column-major layout, so the matrix products below see the same operand).
        X_WB = plant.EvalBodyPoseInWorld(ctx, self._pelvis_body).GetAsMatrix34()
        R_WB, p_body = X_WB[:, :3], X_WB[:, 3]
        if self._v_pelvis is None:
            V_WB = plant.EvalBodySpatialVelocityInWorld(ctx, self._pelvis_body)
            w_body, vz_body = V_WB.rotational(), V_WB.translational()[2]
        else:
            k = self._nq + self._v_pelvis
            w_body, vz_body = x[k:k + 3].copy(), x[k + 5]   # a fresh aligned 3-vector, as the plant's
        single = len(legs) == 1

        # 4.5.1 and 4.5.2
        weight = self._weight_single if single else self._weight_double
        # On Python floats (numpy's scalars cost several times more per operation; the same
        # IEEE operations, so the same bits).
        body = p_body.tolist()
        result.fz = height_force(weight, 1.0 if single else p.weight_overcompensation, body[2],
                                 float(vz_body), float(self._height.Eval(context)[0]),
                                 p.height_kp, p.height_kd, float(w_comp[5]) if single else 0.0)
        rotations, references = feet.rotation.tolist(), feet.reference.tolist()
        roll, pitch, yaw = self._rpy.Eval(context).tolist()
        if not single:
            # Double support: yaw relative to the feet's mean heading (Sec. 4.5.2: the yaw
            # depends on the support), so a recovery step that landed turned is not fought
            # against with the hip yaw joints.
            yaws = [math.atan2(rotations[i][1][0], rotations[i][0][0]) for i in legs]
            yaw += math.atan2(sum(map(math.sin, yaws)) / len(yaws), sum(map(math.cos, yaws)) / len(yaws))
        R_des = rotation_from_rpy(roll, pitch, yaw)
        result.body_torque = _orientation_torque(R_WB, R_des, w_body, self._kp_list, self._kd_list,
                                                 w_comp[:3] if single else _ZERO3)

        # 4.5.3: desired CoP, on vertex lists (planar.py) rather than shapely: the same
        # polygons, a tenth of the cost.
        soles = [feet.vertices(side) for side in _SIDES]
        support = soles[legs[0]] if single else planar.convex_hull(soles[0] + soles[1])
        # The CoP is kept off the very edge in both modes (the paper's note): at the edge the
        # foot tips onto it, and leg kinematics then loses the pelvis.
        shrunk = planar.shrink(support, p.polygon_shrink) or support
        arrival = self._time_to_touchdown(context) if single else math.nan
        if math.isfinite(arrival):
            result.cop = icp_control_arrival(icp, self._desired_icp.Eval(context), arrival, self._omega0, p.k_ic,
                                             shrunk)
        elif not single or planar.covers(support, float(icp[0]), float(icp[1])):
            full = support if (p.double_support_edge_exit and not single) else None
            result.cop = icp_control_inside(icp, self._desired_icp.Eval(context), p.k_ic, shrunk, full)
        else:
            guide = self._guide.Eval(context)
            ref = feet.reference[legs[0], :2]
            result.cop = icp_control_outside(icp, ref, icp if np.isnan(guide).any() else guide,
                                             p.k_guide, shrunk, p.outside_fallback)

        fz = float(result.fz)
        if single:
            # On one foot the yaw torque is held to what the sole holds at this CoP: tau_z
            # alone, or the whole moment about the CoP (yaw_limit_about_cop).
            i = legs[0]
            cx, cy = result.cop.tolist()
            tx, ty, tz = result.body_torque.tolist()
            result.body_torque[2] = _single_support_yaw_torque(p, fz, tx, ty, tz, rotations[i],
                                                               (cx, cy, references[i][2]), references[i], body)

        # 4.5.4
        if single:
            vtps = np.zeros((2, 2))
            vtps[legs[0]] = result.cop
            fractions = np.zeros(2)
            fractions[legs[0]] = 1.0
        else:
            v = virtual_toe_points(result.cop, soles[0], soles[1], support)
            vtps, fractions = v.points, v.fractions
        result.vtp, result.fractions = vtps, fractions

        # 4.5.5: Eqs. 6-11 per stance leg
        torque = np.zeros(NUM_JOINTS)
        hold_links = (-plant.CalcGravityGeneralizedForces(ctx) if p.leg_gravity_compensation
                      else self._zero_hold)
        hold_flat = p.flat_foot_fraction if not single and (
            not self._hold_flat.HasValue(context) or self._hold_flat.Eval(context)[0] > 0.5) else 0.0
        rates = x[self._nq:] if hold_flat > 0.0 else _NONE
        points, shares = vtps.tolist(), fractions.tolist()
        tx, ty, tz = result.body_torque.tolist()
        for i in legs:
            # The leg's share of f_z and of the body torque, as numpy's elementwise products.
            f = shares[i]
            W = np.array(_leg_wrench(f * fz, f * tx, f * ty, f * tz, rotations[i],
                                     (points[i][0], points[i][1], references[i][2]), body))
            J_leg = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._pelvis,
                                                      self._origin, self._feet[i], self._world)
            iv = self._leg_v[i]
            torque[6 * i:6 * i + 6] = J_leg[:, iv].T @ W + hold_links[iv]
            if f < hold_flat:
                # J_leg is the pelvis's velocity relative to the foot: its angular rows for
                # the ankle joints are minus their axes, and minus J_leg v_leg the foot's
                # angular velocity relative to the pelvis.
                w_foot = w_body - J_leg[:3, iv] @ rates[iv]
                Ja = J_leg[:3, iv][:, 4:]
                scale = 1.0 - f / hold_flat
                tau_foot = flat_foot_torque(feet.rotation[i], w_foot, p.flat_foot_kp, p.flat_foot_kd)
                torque[6 * i + 4:6 * i + 6] -= scale * (Ja.T @ tau_foot)
        result.torque = torque
        value.set_value(result)
