"""models/m2v2.urdf against Table A1 of the paper (typed in again here, independently of the
generator), and the nominal standing posture's CoM height."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from m2v2.model import JOINT_NAMES, ModelError, Posture, add_m2v2, nominal_com_height, resolve_model
from m2v2.robot.plant import add_plant

# joint: (parent joint, offset xyz, axis, mass, com xyz, Ixx, Iyy, Izz) -- Table A1, left leg.
TABLE_A1 = {
    "root": (None, (0, 0, 0), None, 24.0, (0, 0, 0), 2.756, 2.756, 0.380),
    "hip_yaw": ("root", (0.0, 0.092, -0.381), "z", 0.2, (0, 0, 0), 5.3e-4, 5.3e-4, 5.3e-4),
    "hip_roll": ("hip_yaw", (0, 0, 0), "x", 0.0, (0, 0, 0), 0.0, 0.0, 0.0),
    "hip_pitch": ("hip_roll", (0, 0, -0.029), "y", 4.6, (-0.0318, 0.006, -0.229), 0.044, 0.044, 0.004),
    "knee": ("hip_pitch", (0, 0, -0.450), "y", 4.3, (-0.025, 0, -0.229), 0.054, 0.054, 0.003),
    "ankle_pitch": ("knee", (0, 0, -0.467), "y", 0.11, (0, 0, 0), 2.6e-4, 2.6e-4, 2.6e-4),
    "ankle_roll": ("ankle_pitch", (0, 0, 0), "x", 0.727, (0.0127, 0, -0.051), 3.63e-4, 0.002, 0.002),
}
AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}


@pytest.fixture(scope="module")
def plant():
    p = MultibodyPlant(0.001)
    instance = add_m2v2(p)
    p.Finalize()
    return p, instance


def test_total_mass_is_table_a1s(plant):
    p, instance = plant
    context = p.CreateDefaultContext()
    total = sum(p.get_body(b).get_mass(context) for b in p.GetBodyIndices(instance))
    assert total == pytest.approx(43.874, abs=1e-9)


def test_twelve_actuated_revolute_joints_and_a_floating_base(plant):
    p, instance = plant
    assert p.num_positions() == 7 + 12 and p.num_velocities() == 6 + 12
    assert p.num_actuators() == 12
    assert p.GetFloatingBaseBodies() == {p.GetBodyByName("pelvis").index()}
    for name in JOINT_NAMES:
        assert isinstance(p.GetJointByName(name, instance), RevoluteJoint)
    actuated = [p.get_joint_actuator(a).joint().name() for a in p.GetJointActuatorIndices()]
    assert tuple(actuated) == JOINT_NAMES


@pytest.mark.parametrize("side,sign", [("l", 1.0), ("r", -1.0)])
@pytest.mark.parametrize("joint", [j for j in TABLE_A1 if j != "root"])
def test_every_row_of_table_a1(plant, side, sign, joint):
    p, instance = plant
    context = p.CreateDefaultContext()
    parent, offset, axis, mass, com, ixx, iyy, izz = TABLE_A1[joint]
    j = p.GetJointByName(f"{side}_{joint}", instance)
    mirror = np.array([1.0, sign, 1.0])
    # Joint offset from the parent joint (all angles zero: frames are aligned with the world).
    X_PF = j.frame_on_parent().GetFixedPoseInBodyFrame()
    assert np.allclose(X_PF.translation(), mirror * np.array(offset), atol=1e-12)
    assert np.allclose(X_PF.rotation().matrix(), np.eye(3))
    assert np.allclose(j.frame_on_child().GetFixedPoseInBodyFrame().GetAsMatrix4(), np.eye(4))
    expected_parent = "pelvis" if parent == "root" else p.GetJointByName(f"{side}_{parent}").child_body().name()
    assert j.parent_body().name() == expected_parent
    assert np.allclose(j.revolute_axis(), AXES[axis])
    body = j.child_body()
    assert body.get_mass(context) == pytest.approx(mass, abs=1e-12)
    if mass > 0:
        assert np.allclose(body.CalcCenterOfMassInBodyFrame(context), mirror * np.array(com), atol=1e-12)
        I_Bcm = body.CalcSpatialInertiaInBodyFrame(context).Shift(
            body.CalcCenterOfMassInBodyFrame(context)).CalcRotationalInertia()
        assert np.allclose(I_Bcm.CopyToFullMatrix3(), np.diag([ixx, iyy, izz]), atol=1e-9)


def test_root_body(plant):
    p, instance = plant
    context = p.CreateDefaultContext()
    pelvis = p.GetBodyByName("pelvis", instance)
    assert pelvis.get_mass(context) == 24.0
    assert np.allclose(pelvis.CalcCenterOfMassInBodyFrame(context), 0.0)
    I = pelvis.CalcSpatialInertiaInBodyFrame(context).CalcRotationalInertia().CopyToFullMatrix3()
    assert np.allclose(I, np.diag([2.756, 2.756, 0.380]))


def test_effort_limits_are_the_sea_force_times_the_moment_arm(plant):
    p, _ = plant
    limits = [p.get_joint_actuator(a).effort_limit() for a in p.GetJointActuatorIndices()]
    arms = [0.04, 0.06, 0.06, 0.06, 0.05, 0.05] * 2
    assert np.allclose(limits, [1300.0 * a for a in arms])


def test_nominal_standing_com_height_matches_the_paper(plant):
    """Paper, Sec. 6.2: z0 ~ 1.0 m and 1/omega0 ~ 0.32 s."""
    p, instance = plant
    z0 = nominal_com_height(p, instance, Posture())
    print(f"nominal standing CoM height z0 = {z0:.4f} m, 1/omega0 = {math.sqrt(z0 / 9.81):.4f} s")
    assert 0.93 < z0 < 1.02
    assert math.sqrt(z0 / 9.81) == pytest.approx(0.32, abs=0.015)


def test_missing_model_file_is_a_clear_error():
    with pytest.raises(ModelError, match="nowhere.urdf"):
        resolve_model("models/nowhere.urdf")
    with pytest.raises(ModelError, match="package://drake_models"):
        resolve_model("package://drake_models/foo.urdf")
    with pytest.raises(ModelError, match="nope.urdf"):
        add_plant(DiagramBuilder(), MultibodyPlantConfig(), model="package://m2v2/nope.urdf")
