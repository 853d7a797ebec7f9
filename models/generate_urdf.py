"""Writes models/m2v2.urdf from Table A1 of Koolen et al. (IJRR 2012, Part 2).

Run `python models/generate_urdf.py` after changing a number below; the URDF is committed so
that users never need this script. Table A1 gives the left leg; the right leg is its mirror
image in y (every y value negated, axes unchanged), as the table's caption says.

What the table lacks (the foot, contact, limits) is chosen here and justified in
BUILD_NOTES.md ("Model choices").
"""

from __future__ import annotations

import pathlib
import sys
from dataclasses import dataclass

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from m2v2.model import LEG_JOINTS, MOMENT_ARMS, SEA_MAX_FORCE, SOLE_DEPTH, SOLE_HALF_WIDTH, SOLE_X  # noqa: E402


# --- Table A1, verbatim (left leg). Offsets are from the parent joint with all angles zero;
# CoM offsets from the joint origin; inertias about the CoM.
@dataclass(frozen=True)
class Row:
    joint: str
    parent: str
    offset: tuple[float, float, float]
    axis: str  # "x", "y", "z" or "floating"
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]


ROOT = Row("root", "", (0.0, 0.0, 0.0), "floating", 24.0, (0.0, 0.0, 0.0), (2.756, 2.756, 0.380))
LEFT_LEG = (
    Row("hip_yaw", "root", (0.0, 0.092, -0.381), "z", 0.2, (0.0, 0.0, 0.0), (5.3e-4, 5.3e-4, 5.3e-4)),
    Row("hip_roll", "hip_yaw", (0.0, 0.0, 0.0), "x", 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    Row("hip_pitch", "hip_roll", (0.0, 0.0, -0.029), "y", 4.6, (-0.0318, 0.006, -0.229), (0.044, 0.044, 0.004)),
    Row("knee", "hip_pitch", (0.0, 0.0, -0.450), "y", 4.3, (-0.025, 0.0, -0.229), (0.054, 0.054, 0.003)),
    Row("ankle_pitch", "knee", (0.0, 0.0, -0.467), "y", 0.11, (0.0, 0.0, 0.0), (2.6e-4, 2.6e-4, 2.6e-4)),
    Row("ankle_roll", "ankle_pitch", (0.0, 0.0, 0.0), "x", 0.727, (0.0127, 0.0, -0.051), (3.63e-4, 0.002, 0.002)),
)

# --- Our choices (BUILD_NOTES.md, "Model choices").
LINK_NAMES = {
    "hip_yaw": "hip_yaw_link",
    "hip_roll": "hip_roll_link",
    "hip_pitch": "thigh",
    "knee": "shin",
    "ankle_pitch": "ankle_pitch_link",
    "ankle_roll": "foot",
}
# Moment arm [m] of each joint's 1.3 kN SEA (effort limit = 1300 N * arm), and the sole,
# come from m2v2.model, so the controller and the URDF cannot disagree.
MOMENT_ARM = dict(zip(LEG_JOINTS, MOMENT_ARMS))
JOINT_LIMITS = {"hip_yaw": (-0.6, 0.6), "hip_roll": (-0.5, 0.5), "hip_pitch": (-1.6, 0.6),
                "knee": (0.0, 2.3), "ankle_pitch": (-0.8, 0.8), "ankle_roll": (-0.5, 0.5)}
VELOCITY_LIMIT = 12.0  # rad/s
CORNER_RADIUS = 0.005      # m, sole-corner spheres for point contact
POINT_STIFFNESS = 2.0e5    # N/m per corner sphere
HC_DISSIPATION = 20.0      # s/m, Hunt-Crossley
FRICTION = 0.9
HYDRO_MODULUS = 5.0e6      # Pa, compliant sole pad
SOLE_PAD = 0.02            # m, thickness of the hydroelastic sole box


def _v(t) -> str:
    return " ".join(f"{x:.6g}" for x in t)


def _inertial(row: Row, y_sign: float) -> str:
    if row.mass == 0.0:
        # Drake accepts a massless body between two joints as long as its child has mass; the
        # hip-roll body of Table A1 is such a body, so it stays massless (total 43.874 kg).
        return ""
    cx, cy, cz = row.com
    ixx, iyy, izz = row.inertia
    return (f'    <inertial>\n      <origin xyz="{_v((cx, y_sign * cy, cz))}" rpy="0 0 0"/>\n'
            f'      <mass value="{row.mass:.6g}"/>\n'
            f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n'
            f'    </inertial>\n')


def _contact_props(hydro: bool) -> str:
    extra = (f'        <drake:compliant_hydroelastic/>\n'
             f'        <drake:hydroelastic_modulus value="{HYDRO_MODULUS:.6g}"/>\n'
             f'        <drake:mesh_resolution_hint value="0.05"/>\n') if hydro else (
             f'        <drake:point_contact_stiffness value="{POINT_STIFFNESS:.6g}"/>\n')
    return (f'      <drake:proximity_properties>\n{extra}'
            f'        <drake:hunt_crossley_dissipation value="{HC_DISSIPATION:.6g}"/>\n'
            f'        <drake:mu_dynamic value="{FRICTION:.6g}"/>\n'
            f'        <drake:mu_static value="{FRICTION:.6g}"/>\n'
            f'      </drake:proximity_properties>\n')


def _foot_geometry(prefix: str) -> str:
    x0, x1 = SOLE_X
    w = SOLE_HALF_WIDTH
    out = []
    # Visual: the foot block from sole to ankle.
    out.append(f'    <visual>\n      <origin xyz="{_v(((x0 + x1) / 2, 0, -SOLE_DEPTH / 2))}"/>\n'
               f'      <geometry><box size="{_v((x1 - x0, 2 * w, SOLE_DEPTH))}"/></geometry>\n'
               f'      <material name="foot"><color rgba="0.3 0.3 0.35 1"/></material>\n    </visual>\n')
    for i, (cx, cy) in enumerate(((x1, w), (x1, -w), (x0, -w), (x0, w))):
        out.append(f'    <collision name="{prefix}sole_corner_{i}">\n'
                   f'      <origin xyz="{_v((cx, cy, -SOLE_DEPTH + CORNER_RADIUS))}"/>\n'
                   f'      <geometry><sphere radius="{CORNER_RADIUS:.6g}"/></geometry>\n'
                   f'{_contact_props(False)}    </collision>\n')
    out.append(f'    <collision name="{prefix}sole_box">\n'
               f'      <origin xyz="{_v(((x0 + x1) / 2, 0, -SOLE_DEPTH + SOLE_PAD / 2))}"/>\n'
               f'      <geometry><box size="{_v((x1 - x0, 2 * w, SOLE_PAD))}"/></geometry>\n'
               f'{_contact_props(True)}    </collision>\n')
    return "".join(out)


#: Thigh and shin as (radius, length) [m], joint to joint: the visual cylinder and the
#: collision capsule, so that a step through the other leg (a bad cross-over) collides in
#: the simulated plant instead of passing through (m2v2.robot.plant filters each leg's own
#: pairs out).
LEG_SEGMENTS = {"hip_pitch": (0.04, 0.45), "knee": (0.035, 0.467)}


def _link_geometry(joint: str, prefix: str) -> str:
    if joint not in LEG_SEGMENTS:
        return ""
    radius, length = LEG_SEGMENTS[joint]
    origin = f'<origin xyz="{_v((0, 0, -length / 2))}"/>'
    name = f"{prefix}{LINK_NAMES[joint]}_capsule"
    return (f'    <visual>\n      {origin}\n'
            f'      <geometry><cylinder radius="{radius:.6g}" length="{length:.6g}"/></geometry>\n'
            f'      <material name="leg"><color rgba="0.7 0.7 0.75 1"/></material>\n    </visual>\n'
            f'    <collision name="{name}">\n      {origin}\n'
            f'      <geometry><drake:capsule radius="{radius:.6g}" length="{length:.6g}"/></geometry>\n'
            f'{_contact_props(False)}    </collision>\n')


def make_urdf() -> str:
    """Returns the URDF text of M2V2 (Table A1, both legs, feet and actuators)."""
    parts = ['<?xml version="1.0"?>\n',
             '<!-- Generated by models/generate_urdf.py from Table A1 of Koolen et al. 2012. -->\n',
             '<robot name="m2v2" xmlns:drake="http://drake.mit.edu">\n',
             '  <link name="pelvis">\n', _inertial(ROOT, 1.0),
             '    <visual>\n      <origin xyz="0 0 -0.15"/>\n'
             '      <geometry><box size="0.25 0.3 0.4"/></geometry>\n'
             '      <material name="body"><color rgba="0.2 0.4 0.8 1"/></material>\n    </visual>\n',
             '  </link>\n']
    for side, y_sign in (("l", 1.0), ("r", -1.0)):
        for row in LEFT_LEG:
            link = f"{side}_{LINK_NAMES[row.joint]}"
            parent = "pelvis" if row.parent == "root" else f"{side}_{LINK_NAMES[row.parent]}"
            ox, oy, oz = row.offset
            lo, hi = JOINT_LIMITS[row.joint]
            effort = SEA_MAX_FORCE * MOMENT_ARM[row.joint]
            axis = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[row.axis]
            geometry = (_foot_geometry(f"{side}_") if row.joint == "ankle_roll"
                        else _link_geometry(row.joint, f"{side}_"))
            parts.append(f'  <link name="{link}">\n{_inertial(row, y_sign)}{geometry}  </link>\n')
            parts.append(
                f'  <joint name="{side}_{row.joint}" type="revolute">\n'
                f'    <parent link="{parent}"/>\n    <child link="{link}"/>\n'
                f'    <origin xyz="{_v((ox, y_sign * oy, oz))}" rpy="0 0 0"/>\n'
                f'    <axis xyz="{_v(axis)}"/>\n'
                f'    <limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:.6g}" '
                f'velocity="{VELOCITY_LIMIT:.6g}"/>\n'
                f'  </joint>\n'
                f'  <transmission type="SimpleTransmission" name="{side}_{row.joint}_transmission">\n'
                f'    <actuator name="{side}_{row.joint}_sea"/>\n'
                f'    <joint name="{side}_{row.joint}"/>\n'
                f'    <mechanicalReduction>1</mechanicalReduction>\n'
                f'  </transmission>\n')
    parts.append('</robot>\n')
    return "".join(parts)


if __name__ == "__main__":
    path = pathlib.Path(__file__).with_name("m2v2.urdf")
    path.write_text(make_urdf())
    print(f"wrote {path}")
