"""Stance sub-controller (Sec. 4.5, Fig. 9): virtual model control of ICP, upper-body
orientation and height through the stance leg(s).

Five modules as plain functions (height 4.5.1, orientation 4.5.2, ICP control 4.5.3, virtual
toe points 4.5.4, virtual support actuators 4.5.5), then the StanceController LeafSystem that
evaluates them every tick on the controller's own MultibodyPlant.

Wrenches are Drake-ordered 6-vectors [torque (3); force (3)], expressed in world, about the
pelvis origin: what a leg exerts on the upper body.
"""

from dataclasses import dataclass, field

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points

from m2v2 import params as check
from m2v2.capturability.geometry import clockwise_vertices
from m2v2.model import FOOT_BODIES, LEG_JOINTS, NUM_JOINTS, PELVIS, GRAVITY, Side, joint_velocity_indices
from m2v2.control.support_geometry import support_polygon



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
def orientation_torque(R_actual: np.ndarray, R_desired: np.ndarray, w_actual: np.ndarray,
                       kp: np.ndarray, kd: np.ndarray, compensation_torque=np.zeros(3)) -> np.ndarray:
    """Torque [N m] (3, world) the stance legs exert on the upper body (Sec. 4.5.2).

    PD on the roll, pitch and yaw of R_desired^T R_actual (the actual orientation relative to
    the desired one), about the desired frame's axes; kp [N m/rad], kd [N m s/rad] per axis;
    w_actual [rad/s] world; compensation_torque: W_comp's torque (single support).
    """
    R_err = RotationMatrix(R_desired.T @ R_actual)
    rpy = RollPitchYaw(R_err).vector()
    w_des_frame = R_desired.T @ w_actual
    return R_desired @ (-kp * rpy - kd * w_des_frame) + compensation_torque


# ------------------------------------------------------------------ 4.5.3 ICP control
def _line_exit(poly: Polygon, inside: np.ndarray, outside: np.ndarray) -> np.ndarray:
    """The point where the segment from `inside` to `outside` leaves convex `poly`."""
    hit = poly.exterior.intersection(LineString([inside, outside]))
    pts = [np.array(g.coords[0]) for g in getattr(hit, "geoms", [hit]) if not g.is_empty]
    if not pts:
        return np.array(nearest_points(poly, Point(outside))[0].coords[0])
    return min(pts, key=lambda p: np.linalg.norm(p - outside))


def icp_control_inside(icp: np.ndarray, desired_icp: np.ndarray, k_ic: float,
                       polygon: Polygon) -> np.ndarray:
    """Desired CoP (2,) [m] for an ICP inside the support polygon (Eq. 2, Fig. 10).

    The tentative CoP r_ic + k_ic (r_ic - r_ic,des) is kept if inside `polygon` (the slightly
    shrunk support polygon); else it is moved back along the line through r_ic and r_ic,des to
    where that line leaves the polygon. An ICP outside the (shrunk) polygon itself gives the
    polygon point nearest to the tentative CoP.
    """
    tentative = icp + k_ic * (icp - desired_icp)
    if polygon.covers(Point(tentative)):
        return tentative
    if polygon.covers(Point(icp)):
        return _line_exit(polygon, icp, tentative)
    return np.array(nearest_points(polygon, Point(tentative))[0].coords[0])


def icp_control_outside(icp: np.ndarray, guide_from: np.ndarray, guide_to: np.ndarray,
                        k_guide: float, foot: Polygon) -> np.ndarray:
    """Desired CoP (2,) [m] for an ICP outside the stance foot (Eqs. 3-4, Fig. 11).

    The guide line L_g runs from `guide_from` (the stance foot's contact reference point)
    through `guide_to` (the planned footstep's reference point, moved by Eq. 3's offsets).
    The control line L_c is parallel to it, on the ICP's side, at k_guide times the ICP's
    distance from L_g (Eq. 4; k_guide > 1 steers the ICP back onto L_g). The CoP is the
    intersection of L_c with the foot polygon closest to the ICP, else the foot vertex closest
    to L_c.
    """
    d = guide_to - guide_from
    norm = np.linalg.norm(d)
    if norm < 1e-9:
        d, norm = icp - guide_from, np.linalg.norm(icp - guide_from)
    d = d / norm
    n = np.array([-d[1], d[0]])  # left normal of L_g
    offset = k_guide * float(n @ (icp - guide_from))
    base = guide_from + offset * n
    reach = 10.0 * (1.0 + float(np.max(np.abs(np.asarray(foot.bounds)))) + np.linalg.norm(icp))
    control = LineString([base - reach * d, base + reach * d])
    hit = foot.intersection(control)
    if not hit.is_empty:
        pts = [np.array(c) for g in getattr(hit, "geoms", [hit]) for c in g.coords]
        return min(pts, key=lambda p: np.linalg.norm(p - icp))
    V = clockwise_vertices(foot)
    return V[np.argmin(np.abs((V - base) @ n))]


# ------------------------------------------------------------ 4.5.4 virtual toe points
@dataclass
class VirtualToePoints:
    """VTPs (2, 2) [m] and leg support fractions (2,) for legs 0 (left) and 1 (right)."""

    points: np.ndarray
    fractions: np.ndarray


def _chord_midpoint(foot: Polygon, point: np.ndarray, direction: np.ndarray, reach: float) -> np.ndarray:
    line = LineString([point - reach * direction, point + reach * direction])
    chord = foot.intersection(line)
    if chord.is_empty:  # the line misses this foot: take the foot point nearest to it
        return np.array(nearest_points(foot, line)[0].coords[0])
    xs = np.array([c for g in getattr(chord, "geoms", [chord]) for c in g.coords])
    s = (xs - point) @ direction
    return point + 0.5 * (s.min() + s.max()) * direction


def connecting_edges(foot0: Polygon, foot1: Polygon) -> list[tuple[np.ndarray, np.ndarray]]:
    """The edges of the double-support polygon (convex hull of both feet) that join a vertex
    of one foot to a vertex of the other: L1 and L2 of Fig. 12."""
    hull = clockwise_vertices(foot0.union(foot1).convex_hull)
    on0 = [foot0.buffer(1e-9).covers(Point(v)) for v in hull]
    edges = []
    for i in range(len(hull)):
        j = (i + 1) % len(hull)
        if on0[i] != on0[j]:
            edges.append((hull[i], hull[j]))
    return edges


def virtual_toe_points(cop: np.ndarray, foot0: Polygon, foot1: Polygon) -> VirtualToePoints:
    """Double-support VTPs and leg support fractions (Sec. 4.5.4, Fig. 12, Eq. 5).

    L_vtp passes through the desired CoP and the intersection of the connecting edges L1, L2
    (parallel to them when they are parallel); each VTP is the midpoint of L_vtp's chord
    through that foot; w_i = |r_cop - r_vtp,1-i| / |r_vtp,0 - r_vtp,1|. A CoP beyond a foot's
    chord midpoint (on the outside of that foot) becomes that foot's VTP with fraction 1.
    Feet that touch or overlap have no two connecting edges; L_vtp then runs through the CoP
    along the line joining the feet's centroids.
    """
    cop = np.asarray(cop, dtype=float)
    edges = connecting_edges(foot0, foot1)
    if len(edges) != 2:
        c0, c1 = np.array(foot0.centroid.coords[0]), np.array(foot1.centroid.coords[0])
        joint = c1 - c0 if np.linalg.norm(c1 - c0) > 1e-9 else np.array([0.0, 1.0])
        edges = [(cop, cop + joint)] * 2   # "parallel edges" along the joint: L_vtp follows it
    (a1, b1), (a2, b2) = edges
    d1, d2 = b1 - a1, b2 - a2
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) < 1e-9 * np.linalg.norm(d1) * np.linalg.norm(d2):
        direction = d1 / np.linalg.norm(d1)
    else:
        t = ((a2 - a1)[0] * d2[1] - (a2 - a1)[1] * d2[0]) / cross
        X = a1 + t * d1
        direction = cop - X
        norm = np.linalg.norm(direction)
        direction = d1 / np.linalg.norm(d1) if norm < 1e-12 else direction / norm
    reach = 10.0 * (1.0 + max(foot0.length, foot1.length) + float(np.linalg.norm(cop)))
    m0 = _chord_midpoint(foot0, cop, direction, reach)
    m1 = _chord_midpoint(foot1, cop, direction, reach)
    s0, s1, sc = float((m0 - cop) @ direction), float((m1 - cop) @ direction), 0.0
    # Orient the line from foot 0 to foot 1.
    if s0 > s1:
        s0, s1, sc = -s0, -s1, -sc
    if sc <= s0:
        return VirtualToePoints(np.array([cop, m1]), np.array([1.0, 0.0]))
    if sc >= s1:
        return VirtualToePoints(np.array([m0, cop]), np.array([0.0, 1.0]))
    span = np.linalg.norm(m0 - m1)
    w0 = np.linalg.norm(cop - m1) / span
    return VirtualToePoints(np.array([m0, m1]), np.array([w0, 1.0 - w0]))


# ------------------------------------------------------ 4.5.5 virtual support actuators
def vtp_jacobian(p_vtp: np.ndarray, R_foot: np.ndarray, p_body: np.ndarray) -> np.ndarray:
    """J_vtp (6, 2): the spatial velocity [w; v] (world, about the body origin p_body) that the
    two virtual pin joints at p_vtp (axes: the foot frame's x and y, R_foot world-from-foot)
    produce per unit joint rate. Its transpose maps a wrench on the body to the virtual
    joints' torques (Eq. 8)."""
    J = np.zeros((6, 2))
    for k in range(2):
        axis = R_foot[:, k]
        J[:3, k] = axis
        J[3:, k] = np.cross(axis, p_body - p_vtp)
    return J


def leg_wrench(fz: float, torque: np.ndarray, J_vtp: np.ndarray) -> np.ndarray:
    """The full wrench [tau; f] (6, world) one leg exerts on the body (Eqs. 7-10): given its
    share f_z,i and tau_i, f_x,i and f_y,i make the virtual pin joints' torques zero,
    tau_vtp = J_vtp^T W = J_2x2^T (f_x, f_y) + J_4x2^T (f_z, tau) = 0 (J_4x2 per the erratum)."""
    J2 = J_vtp[[3, 4], :]            # rows multiplying f_x, f_y
    J4 = J_vtp[[5, 0, 1, 2], :]      # rows multiplying f_z, tau_x, tau_y, tau_z
    fxy = -np.linalg.solve(J2.T, J4.T @ np.concatenate([[fz], torque]))
    return np.concatenate([torque, [fxy[0], fxy[1], fz]])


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
    single_support_yaw_arm [m]: on one foot the yaw torque is limited to this times f_z, about
    what the sole's friction can hold (mu ~0.9 over a ~3 cm mean radius): asking more only
    spins the stance foot, which also ruins the leg-kinematics estimate.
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


@dataclass
class StanceOutput:
    """One tick's result (the cache entry): torques (12) and what Fig. 9 passes around."""

    torque: np.ndarray = field(default_factory=lambda: np.zeros(NUM_JOINTS))
    cop: np.ndarray = field(default_factory=lambda: np.zeros(2))
    vtp: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    fractions: np.ndarray = field(default_factory=lambda: np.zeros(2))
    fz: float = 0.0
    body_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))


class StanceController(LeafSystem):
    """Virtual model control of the stance leg(s) (Sec. 4.5, Fig. 9).

    Inputs: `estimated_state` ([q; v]); `feet` (abstract FeetState from SupportGeometry);
      `legs_in_stance` (2: left, right, > 0.5 = stance); `icp` (2) [m]; `desired_icp` (2) [m];
      `guide_point` (2) [m]: the planned step's guide point (Eq. 3), used when the ICP is
      outside the stance foot (NaN: guide toward the ICP); `w_comp` (6, [tau; f] world, on
      the body at the pelvis origin, from the swing sub-controller; zero in double support);
      `desired_pelvis_rpy` (3) [rad], in double support with the yaw relative to the feet's
      mean heading; `desired_pelvis_height` (1) [m].
    Outputs: `stance_torque` (12) [N m], zero on swing-leg joints; for logging `desired_cop`
      (2), `virtual_toe_points` (4), `leg_support_fractions` (2), `fz` (1) [N], `body_torque` (3).
    """

    def __init__(self, plant: MultibodyPlant, params: StanceParams = StanceParams()):
        super().__init__()
        params.validate()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._params = params
        self._pelvis_body = plant.GetBodyByName(PELVIS)
        self._pelvis = self._pelvis_body.body_frame()
        self._feet = [plant.GetBodyByName(FOOT_BODIES[s]).body_frame() for s in Side]
        instance = self._pelvis_body.model_instance()
        iv = joint_velocity_indices(plant, instance)
        self._leg_v = [iv[:len(LEG_JOINTS)], iv[len(LEG_JOINTS):]]
        ctx = self._context
        total = plant.CalcTotalMass(ctx)
        leg = sum(plant.GetJointByName(f"l_{j}").child_body().get_mass(ctx) for j in LEG_JOINTS)
        self._weight_double = total * GRAVITY
        self._weight_single = (total - leg) * GRAVITY  # body and stance leg (Sec. 4.5.1)
        self._kp_rpy = np.asarray(params.orientation_kp, dtype=float)
        self._kd_rpy = np.asarray(params.orientation_kd, dtype=float)

        self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self.DeclareVectorInputPort("legs_in_stance", 2)
        self.DeclareVectorInputPort("icp", 2)
        self.DeclareVectorInputPort("desired_icp", 2)
        self.DeclareVectorInputPort("guide_point", 2)
        self.DeclareVectorInputPort("w_comp", 6)
        self.DeclareVectorInputPort("desired_pelvis_rpy", 3)
        self.DeclareVectorInputPort("desired_pelvis_height", 1)
        self._cache = self.DeclareCacheEntry(
            "stance_output", ValueProducer(allocate=lambda: AbstractValue.Make(StanceOutput()),
                                           calc=self._calc),
            {self.all_input_ports_ticket()})
        out = lambda f: (lambda c, o: o.SetFromVector(f(self._cache.Eval(c))))  # noqa: E731
        self.DeclareVectorOutputPort("stance_torque", NUM_JOINTS, out(lambda r: r.torque))
        self.DeclareVectorOutputPort("desired_cop", 2, out(lambda r: r.cop))
        self.DeclareVectorOutputPort("virtual_toe_points", 4, out(lambda r: r.vtp.reshape(4)))
        self.DeclareVectorOutputPort("leg_support_fractions", 2, out(lambda r: r.fractions))
        self.DeclareVectorOutputPort("fz", 1, out(lambda r: [r.fz]))
        self.DeclareVectorOutputPort("body_torque", 3, out(lambda r: r.body_torque))

    def _calc(self, context, value):
        p = self._params
        plant, ctx = self._plant, self._context
        x = self.GetInputPort("estimated_state").Eval(context)
        plant.SetPositionsAndVelocities(ctx, x)
        feet = self.GetInputPort("feet").Eval(context)
        stance = self.GetInputPort("legs_in_stance").Eval(context) > 0.5
        icp = self.GetInputPort("icp").Eval(context)
        w_comp = self.GetInputPort("w_comp").Eval(context)
        legs = [i for i in range(2) if stance[i]]
        result = StanceOutput()
        if not legs:
            value.set_value(result)
            return
        X_WB = plant.CalcRelativeTransform(ctx, plant.world_frame(), self._pelvis)
        p_body = X_WB.translation()
        V_WB = plant.EvalBodySpatialVelocityInWorld(ctx, self._pelvis_body)
        single = len(legs) == 1

        # 4.5.1 and 4.5.2
        weight = self._weight_single if single else self._weight_double
        result.fz = height_force(weight, 1.0 if single else p.weight_overcompensation, p_body[2],
                                 V_WB.translational()[2],
                                 float(self.GetInputPort("desired_pelvis_height").Eval(context)[0]),
                                 p.height_kp, p.height_kd, w_comp[5] if single else 0.0)
        rpy = self.GetInputPort("desired_pelvis_rpy").Eval(context).copy()
        if not single:
            # Double support: yaw relative to the feet's mean heading (Sec. 4.5.2: the yaw
            # depends on the support), so a recovery step that landed turned is not fought
            # against with the hip yaw joints.
            yaws = [math.atan2(feet.rotation[i][1, 0], feet.rotation[i][0, 0]) for i in legs]
            rpy[2] += math.atan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws)))
        R_des = RollPitchYaw(rpy).ToRotationMatrix().matrix()
        result.body_torque = orientation_torque(X_WB.rotation().matrix(), R_des, V_WB.rotational(),
                                                self._kp_rpy, self._kd_rpy,
                                                w_comp[:3] if single else np.zeros(3))
        if single:
            limit = p.single_support_yaw_arm * max(result.fz, 0.0)
            result.body_torque[2] = float(np.clip(result.body_torque[2], -limit, limit))

        # 4.5.3: desired CoP
        support = support_polygon(feet.polygons, stance)
        # The CoP is kept off the very edge in both modes (the paper's note): at the edge the
        # foot tips onto it, and leg kinematics then loses the pelvis.
        shrunk = support.buffer(-p.polygon_shrink)
        shrunk = shrunk if not shrunk.is_empty else support
        if support.covers(Point(icp)) or not single:
            result.cop = icp_control_inside(icp, self.GetInputPort("desired_icp").Eval(context),
                                            p.k_ic, shrunk)
        else:
            guide = self.GetInputPort("guide_point").Eval(context)
            ref = feet.reference[legs[0], :2]
            result.cop = icp_control_outside(icp, ref, icp if np.any(np.isnan(guide)) else guide,
                                             p.k_guide, shrunk)

        # 4.5.4
        if single:
            vtps = np.zeros((2, 2))
            vtps[legs[0]] = result.cop
            fractions = np.zeros(2)
            fractions[legs[0]] = 1.0
        else:
            v = virtual_toe_points(result.cop, feet.polygons[0], feet.polygons[1])
            vtps, fractions = v.points, v.fractions
        result.vtp, result.fractions = vtps, fractions

        # 4.5.5: Eqs. 6-11 per stance leg
        torque = np.zeros(NUM_JOINTS)
        hold_links = (-plant.CalcGravityGeneralizedForces(ctx) if p.leg_gravity_compensation
                      else np.zeros(plant.num_velocities()))
        for i in legs:
            sole_z = feet.reference[i, 2]
            J_vtp = vtp_jacobian(np.array([vtps[i, 0], vtps[i, 1], sole_z]), feet.rotation[i], p_body)
            W = leg_wrench(fractions[i] * result.fz, fractions[i] * result.body_torque, J_vtp)
            J_leg = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._pelvis,
                                                      np.zeros(3), self._feet[i], plant.world_frame())
            torque[6 * i:6 * i + 6] = J_leg[:, self._leg_v[i]].T @ W + hold_links[self._leg_v[i]]
        result.torque = torque
        value.set_value(result)
