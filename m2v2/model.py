"""The M2V2 model: where the URDF lives, its joint layout, feet and nominal standing posture.

Everything here describes `models/m2v2.urdf` (Table A1 of Koolen et al. 2012, Appendix A),
so that controllers, estimators and tests agree on names, orders and foot geometry.
"""


import enum
import pathlib
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex


def _models_dir() -> pathlib.Path:
    # Installed from a wheel, models/ ships inside the package as m2v2/models; in a source
    # checkout (and an editable install) it is the top-level models/ beside the package.
    here = pathlib.Path(__file__).resolve().parent
    for candidate in (here / "models", here.parent / "models"):
        if (candidate / "package.xml").is_file():
            return candidate
    return here / "models"


MODELS_DIR = _models_dir()
PACKAGE_XML = MODELS_DIR / "package.xml"
DEFAULT_MODEL_URL = "package://m2v2/m2v2.urdf"

#: Standard gravity [m/s^2] (DESIGN.md's convention; the plants use Drake's default, the same).
GRAVITY = 9.81
#: Largest force of one series elastic actuator [N] (Sec. 3); joint effort limits are this
#: times each joint's moment arm.
SEA_MAX_FORCE = 1300.0


class Side(enum.IntEnum):
    """A leg. The value is the index of the leg in every per-leg array (left first)."""

    LEFT = 0
    RIGHT = 1

    @property
    def other(self) -> "Side":
        """The opposite leg."""
        return Side(1 - self)

    @property
    def prefix(self) -> str:
        """'l' or 'r': the prefix of the leg's joint and body names in the URDF."""
        return "l" if self == Side.LEFT else "r"

    @property
    def sign(self) -> float:
        """+1 for the left leg, -1 for the right: the sign of its side's y in the body frame."""
        return 1.0 if self == Side.LEFT else -1.0

    @classmethod
    def from_name(cls, name: str) -> "Side":
        """'left' or 'right' (as scenario files spell it) to a Side; ValueError otherwise."""
        try:
            return cls[name.upper()]
        except (KeyError, AttributeError):
            raise ValueError(f"expected 'left' or 'right', got {name!r}") from None


LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
#: Actuated joint names in the plant's actuation order (left leg, then right leg).
JOINT_NAMES = tuple(f"{s.prefix}_{j}" for s in Side for j in LEG_JOINTS)
NUM_JOINTS = len(JOINT_NAMES)
PELVIS = "pelvis"
#: Foot (ankle-roll) body names, indexed by Side.
FOOT_BODIES = tuple(f"{s.prefix}_foot" for s in Side)

#: Sole geometry in the foot (ankle-roll) frame; see models/generate_urdf.py and BUILD_NOTES.md.
SOLE_DEPTH = 0.07
SOLE_X = (-0.07, 0.15)
SOLE_HALF_WIDTH = 0.055
#: Moment arm [m] of each joint's SEA, in leg-joint order (effort limit = 1.3 kN x arm).
MOMENT_ARMS = (0.04, 0.06, 0.06, 0.06, 0.05, 0.05)
#: Midpoint between the hip joints, in the pelvis frame: where pushes are applied (Sec. 5).
HIP_MIDPOINT_IN_PELVIS = np.array([0.0, 0.0, -0.381])


def sole_polygon_in_foot() -> np.ndarray:
    """Sole rectangle corners (4, 2) in the foot frame's x-y, counter-clockwise, metres."""
    x0, x1 = SOLE_X
    w = SOLE_HALF_WIDTH
    return np.array([[x1, w], [x0, w], [x0, -w], [x1, -w]])


def sole_corners_in_foot() -> np.ndarray:
    """Sole rectangle corners (4, 3) in the foot frame, metres: sole_polygon_in_foot's
    order, at the sole's height (-SOLE_DEPTH)."""
    return np.column_stack([sole_polygon_in_foot(), -SOLE_DEPTH * np.ones(4)])


def sole_r_max() -> float:
    """r_max [m] of Sec. 4.2: the largest distance from the contact reference point to the
    sole's edge (its farthest corner), for a foot whose orientation may be chosen freely."""
    c = contact_reference_point_in_foot()[:2]
    return float(np.max(np.linalg.norm(sole_polygon_in_foot() - c, axis=1)))


def nominal_com_height(plant: MultibodyPlant, instance: ModelInstanceIndex, posture: "Posture") -> float:
    """z0 [m]: the CoM height standing in `posture` with the soles on the ground (the 3D-LIPM
    height of Part 1; paper: about 1.0 m)."""
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, standing_state(plant, instance, posture, ground_clearance=0.0))
    return float(plant.CalcCenterOfMassPositionInWorld(context)[2])


def contact_reference_point_in_foot() -> np.ndarray:
    """The contact reference point: the sole centroid, in the foot frame (3,), metres.

    Fig. 6 of the paper takes the foot centroid as the contact reference point; so do we.
    """
    return np.array([0.5 * (SOLE_X[0] + SOLE_X[1]), 0.0, -SOLE_DEPTH])


class ModelError(ValueError):
    """The robot model file is missing or is not the M2V2 model this package expects."""


def resolve_model(model: str = DEFAULT_MODEL_URL) -> str:
    """Checks that `model` (a path or package://m2v2/ URL) names an existing file.

    Returns the URL or absolute path to hand to Parser; raises ModelError naming the file.
    """
    if model.startswith("package://"):
        if not model.startswith("package://m2v2/"):
            raise ModelError(f"model '{model}': only package://m2v2/ is resolvable offline")
        path = MODELS_DIR / model[len("package://m2v2/"):]
        if not path.is_file():
            raise ModelError(f"model file not found: '{model}' (looked for {path})")
        return model
    path = pathlib.Path(model).expanduser()
    if not path.is_file():
        raise ModelError(f"model file not found: '{model}'")
    return str(path.resolve())


def add_m2v2(plant: MultibodyPlant, model: str = DEFAULT_MODEL_URL) -> ModelInstanceIndex:
    """Parses M2V2 into `plant` (not yet finalized) and returns its model instance.

    `model` is a package://m2v2/ URL or a file path. Raises ModelError for a missing file or
    a model without the 12 named leg joints.
    """
    resolved = resolve_model(model)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    if resolved.startswith("package://"):
        (instance,) = parser.AddModels(url=resolved)
    else:
        (instance,) = parser.AddModels(file_name=resolved)
    for joint in JOINT_NAMES:
        if not plant.HasJointNamed(joint, instance):
            raise ModelError(f"model '{model}' has no joint '{joint}'")
    return instance


@dataclass
class Posture:
    """Nominal standing posture (Sec. 4.5.1: stand with slightly bent knees).

    knee_bend [rad]: knee angle; hip and ankle pitch split it so the foot stays flat and
    the ankle stays under the hip. The pelvis is upright and the feet under the hips.
    """

    knee_bend: float = 0.8
    hip_roll: float = 0.0

    def joint_positions(self) -> np.ndarray:
        """The 12 joint angles [rad], in JOINT_NAMES order."""
        half = 0.5 * self.knee_bend
        leg = {"hip_yaw": 0.0, "hip_roll": 0.0, "hip_pitch": -half, "knee": self.knee_bend,
               "ankle_pitch": -half, "ankle_roll": 0.0}
        q = []
        for side in Side:
            sign = side.sign
            for j in LEG_JOINTS:
                if j == "hip_roll":
                    q.append(sign * self.hip_roll)
                elif j == "ankle_roll":
                    q.append(-sign * self.hip_roll)
                else:
                    q.append(leg[j])
        return np.array(q)


def joint_position_indices(plant: MultibodyPlant, instance: ModelInstanceIndex) -> np.ndarray:
    """Indices into the plant's q of the 12 leg joints, in JOINT_NAMES order."""
    return np.array([plant.GetJointByName(j, instance).position_start() for j in JOINT_NAMES])


def joint_velocity_indices(plant: MultibodyPlant, instance: ModelInstanceIndex) -> np.ndarray:
    """Indices into the plant's v of the 12 leg joints, in JOINT_NAMES order."""
    return np.array([plant.GetJointByName(j, instance).velocity_start() for j in JOINT_NAMES])


def standing_state(plant: MultibodyPlant, instance: ModelInstanceIndex, posture: Posture,
                   pelvis_xy=(0.0, 0.0), yaw: float = 0.0, ground_clearance: float = 0.0005
                   ) -> np.ndarray:
    """Full plant state [q; v] with both soles flat on z = 0 in the given posture, at rest.

    The pelvis height is chosen so the lower sole is `ground_clearance` above the ground
    (a little air lets the contact settle instead of starting in penetration).
    """
    context = plant.CreateDefaultContext()
    pelvis = plant.GetBodyByName(PELVIS, instance)
    q_joints = posture.joint_positions()
    iq = joint_position_indices(plant, instance)
    q = plant.GetPositions(context).copy()
    q[iq] = q_joints
    plant.SetPositions(context, q)
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(RotationMatrix.MakeZRotation(yaw),
                                                          [pelvis_xy[0], pelvis_xy[1], 0.0]))
    lowest = min(
        plant.CalcPointsPositions(context, plant.GetBodyByName(FOOT_BODIES[s], instance).body_frame(),
                                  contact_reference_point_in_foot(), plant.world_frame())[2, 0]
        for s in Side)
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(
        RotationMatrix.MakeZRotation(yaw), [pelvis_xy[0], pelvis_xy[1], -lowest + ground_clearance]))
    return np.concatenate([plant.GetPositions(context), np.zeros(plant.num_velocities())])


def standing_pelvis_height(plant: MultibodyPlant, instance: ModelInstanceIndex, posture: Posture) -> float:
    """The pelvis origin's height [m] standing in `posture` with the soles on the ground (the
    stance controller's desired height)."""
    q = standing_state(plant, instance, posture, ground_clearance=0.0)
    pelvis = plant.GetBodyByName(PELVIS, instance)
    return float(q[pelvis.floating_positions_start() + 6])   # after the quaternion: x, y, z


def foot_reference_positions(plant: MultibodyPlant, instance: ModelInstanceIndex,
                             state: np.ndarray) -> np.ndarray:
    """World positions (2, 3) of the left and right contact reference points for `state`."""
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    return np.array([
        plant.CalcPointsPositions(context, plant.GetBodyByName(FOOT_BODIES[s], instance).body_frame(),
                                  contact_reference_point_in_foot(), plant.world_frame())[:, 0]
        for s in Side])
