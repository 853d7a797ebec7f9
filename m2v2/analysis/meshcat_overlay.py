"""What a capture-point roboticist watches, drawn in Meshcat over the robot, live and in the
recorded replay: the ICP, the desired and measured CoP, the CoM projection, the support
polygon, the 1-step capture region (filled), the step target, footprints of the steps taken
and the push as an arrow while it acts (Sec. 4.2-4.5, Figs. 5-6, 14-15).

Drake's Meshcat recording animates only SetTransform and SetProperty calls (MeshcatAnimation
has no SetObject). Markers of fixed shape (points, the step target, the arrow) are therefore
moved by transforms and shown or hidden by the "visible" property. Shapes that change (the
capture region, the support polygon) are, while recording, a growing pool of meshes: a new
mesh each time the shape changes by more than 2 mm, shown from that frame until the
next one replaces it; live (not recording) one mesh per shape is replaced in place.

Numerics first (plain functions), the LeafSystem last.
"""

from dataclasses import dataclass

import numpy as np
import shapely
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Cylinder, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus, LeafSystem
from shapely.geometry import Polygon

from m2v2 import params as check
from m2v2.control.support_geometry import FeetBodies, feet_state, support_polygon
from m2v2.model import HIP_MIDPOINT_IN_PELVIS, PELVIS, sole_polygon_in_foot

#: Root of every overlay object in the Meshcat scene tree.
ROOT = "/overlays"
#: Heights [m] above the ground at which the flat overlays are drawn, lowest first, so the
#: filled region never hides the support polygon's outline or the points.
_Z_REGION, _Z_SUPPORT, _Z_FOOTPRINT, _Z_POINT = 0.002, 0.004, 0.003, 0.006
#: A shape is redrawn once a vertex moves more than this [m] (finer is invisible at 1:1).
_SHAPE_TOLERANCE = 2e-3
_ARROW_LENGTH = 0.45    # [m], the push arrow's length at any force (its direction is the news)
_RATE_MAX = 200.0       # [Hz]; Meshcat's own visualizer publishes at 32-64 Hz


@dataclass
class OverlayParams:
    """Meshcat overlays of a run (`visualization:` in a scenario): `enabled` draws them
    whenever the run has a Meshcat (a replay.html or `m2v2 interactive`); `rate` [Hz] is how
    often they are redrawn (and recorded)."""

    enabled: bool = True
    rate: float = 20.0

    def validate(self, where: str = "visualization") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        if not isinstance(self.enabled, bool):
            raise ValueError(f"{where}.enabled: expected true or false, got {self.enabled!r}")
        check.number(where, "rate", self.rate, lo=0.0, lo_open=True, hi=_RATE_MAX)


def region_pieces(vertices: np.ndarray) -> list[np.ndarray]:
    """The polygons (each (k, 2) [m], k >= 3) of a capture_region_vertices record
    ([count, x0, y0, ...], pieces separated by a NaN pair; m2v2.capturability.capture_region.
    vertices_vector). A record whose count is 0 or NaN is the empty region."""
    count = vertices[0]
    if not np.isfinite(count) or count < 1:
        return []
    pts = np.asarray(vertices[1:1 + 2 * int(count)], dtype=float).reshape(-1, 2)
    breaks = np.flatnonzero(~np.isfinite(pts[:, 0]))
    pieces = []
    for piece in np.split(pts, breaks):
        piece = piece[np.all(np.isfinite(piece), axis=1)]
        if len(piece) > 1 and np.allclose(piece[0], piece[-1]):
            piece = piece[:-1]   # the closing vertex of the exterior ring
        if len(piece) >= 3:
            pieces.append(piece)
    return pieces


def triangulate(pieces: list[np.ndarray], z: float) -> tuple[np.ndarray, np.ndarray]:
    """A filled triangle mesh of the polygons `pieces` (convex or not) at height z [m]:
    vertices (3, n) [m] and faces (3, m) int32, from shapely's constrained Delaunay
    triangulation (so a non-convex capture region is filled exactly, not by its hull)."""
    tris = []
    for piece in pieces:
        poly = Polygon(piece)
        if not poly.is_valid:
            poly = poly.buffer(0)
        if poly.is_empty or not poly.area > 0:
            continue
        for t in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
            tris.append(shapely.get_coordinates(t.exterior)[:3])
    if not tris:
        return np.zeros((3, 0)), np.zeros((3, 0), dtype=np.int32)
    xy = np.concatenate(tris)
    vertices = np.vstack([xy.T, np.full(len(xy), z)])
    faces = np.arange(len(xy), dtype=np.int32).reshape(-1, 3).T
    return vertices, faces


def same_shape(a: np.ndarray | None, b: np.ndarray | None, tol: float = _SHAPE_TOLERANCE) -> bool:
    """Whether two vertex arrays describe the same drawing to within `tol` [m]."""
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


def arrow_pose(tail: np.ndarray, direction: np.ndarray) -> RigidTransform:
    """The pose, in world, of an arrow modelled along its frame's +z from the origin: at
    `tail` [m] (3), its +z along `direction` (3, any length but zero)."""
    d = direction / np.linalg.norm(direction)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s, c = np.linalg.norm(axis), float(z @ d)
    if s < 1e-9:   # along +z or -z: no unique axis
        R = RotationMatrix() if c > 0 else RotationMatrix.MakeXRotation(np.pi)
    else:
        R = RotationMatrix(AngleAxis(np.arctan2(s, c), axis / s))
    return RigidTransform(R, tail)


class _Shape:
    """One filled shape that changes over the run (module docstring): while
    recording, a pool of meshes shown one at a time; live, one mesh replaced in place."""

    def __init__(self, meshcat: Meshcat, path: str, rgba: Rgba):
        self._meshcat, self._path, self._rgba = meshcat, path, rgba
        self.reset()

    def reset(self):
        self._drawn: np.ndarray | None = None   # what is shown now (None: nothing)
        self._count = 0
        self._shown: str | None = None

    @property
    def count(self) -> int:
        """How many meshes have been sent (the pool's size while recording)."""
        return self._count

    def draw(self, pieces: list[np.ndarray], z: float, t: float, recording: bool):
        key = np.concatenate(pieces) if pieces else None
        if same_shape(key, self._drawn):
            return
        self._drawn = key
        m = self._meshcat
        path = f"{self._path}/{self._count}" if recording else f"{self._path}/live"
        if self._shown is not None and (recording or key is None):
            m.SetProperty(self._shown, "visible", False, t)
            self._shown = None
        if key is None:
            return
        vertices, faces = triangulate(pieces, z)
        m.SetTriangleMesh(path, vertices, faces, self._rgba)
        if recording:   # hidden in the saved scene and in the replay until its frame
            m.SetProperty(path, "visible", False)
            m.SetProperty(path, "visible", False, 0.0)
        m.SetProperty(path, "visible", True, t)
        self._shown = path
        self._count += 1


class MeshcatOverlay(LeafSystem):
    """Draws the controller's view in Meshcat at `params.rate` Hz (a publish event), live and,
    while `meshcat` records, into the recording (module docstring).

    Inputs (any may be left unconnected; its overlay is then not drawn):
      `estimated_state` ([q; v] of the controller's plant layout): feet and hips as the
        controller believes them, for the support polygon, footprints and the push arrow;
      `com` (3) [m]: the CoM, drawn projected on the ground;
      `icp` (2) [m], `desired_cop` (2) [m], `measured_cop` (2) [m] (the force plate's);
      `capture_region_vertices` (1 + 2 max_vertices, the record of capture_region.
        vertices_vector) [m]: the 1-step capture region, filled;
      `legs_in_stance` (2: left, right, 1 = stance): the support polygon (Sec. 4.2) and a
        footprint at each touchdown;
      `step_target` (3: swing ankle x, y [m], yaw [rad]; NaN for none): the planned step,
        drawn as the sole there (filled);
      `push_force` (3) [N, world]: an arrow into the hip midpoint while nonzero.
    All positions are world frame, drawn on the ground plane (z = 0).

    What has been sent to Meshcat is bookkept in this object, as Drake's MeshcatVisualizer
    does (Meshcat is outside the Context); an initialization event clears it with the scene.
    """

    def __init__(self, meshcat: Meshcat, plant: MultibodyPlant, params: OverlayParams = OverlayParams(),
                 max_vertices: int = 96):
        super().__init__()
        params.validate()
        self._meshcat = meshcat
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()   # scratch: set from the input each publish
        self._feet = FeetBodies(plant)
        self._pelvis = plant.GetBodyByName(PELVIS)
        self._in = {
            "estimated_state": self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states()),
            "com": self.DeclareVectorInputPort("com", 3),
            "icp": self.DeclareVectorInputPort("icp", 2),
            "desired_cop": self.DeclareVectorInputPort("desired_cop", 2),
            "measured_cop": self.DeclareVectorInputPort("measured_cop", 2),
            "capture_region_vertices": self.DeclareVectorInputPort("capture_region_vertices", 1 + 2 * max_vertices),
            "legs_in_stance": self.DeclareVectorInputPort("legs_in_stance", 2),
            "step_target": self.DeclareVectorInputPort("step_target", 3),
            "push_force": self.DeclareVectorInputPort("push_force", 3),
        }
        self.DeclarePeriodicPublishEvent(1.0 / params.rate, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclareForcedPublishEvent(self._publish)   # ForcedPublish draws now, e.g. after a reset
        self._region = _Shape(meshcat, f"{ROOT}/capture_region", Rgba(0.9, 0.2, 0.2, 0.35))
        # Filled too: WebGL draws lines one pixel wide whatever width is asked.
        self._support = _Shape(meshcat, f"{ROOT}/support_polygon", Rgba(0.2, 0.45, 1.0, 0.45))
        self._last_stance = np.zeros(2)
        self._footprints = 0
        self._made = False
        self._recording = False   # pool the changing shapes (set_recording)

    @property
    def pool_sizes(self) -> dict[str, int]:
        """Meshes sent so far per changing shape (capture region, support polygon, footprints)."""
        return {"capture_region": self._region.count, "support_polygon": self._support.count,
                "footprints": self._footprints}

    def _make_markers(self):
        m = self._meshcat
        # Discs a few cm across: readable at a whole-robot view, smaller than the 11 cm sole.
        for name, rgba, radius in (("icp", Rgba(0.85, 0.05, 0.05, 1), 0.03),
                                   ("desired_cop", Rgba(0.1, 0.3, 0.95, 1), 0.022),
                                   ("measured_cop", Rgba(0.1, 0.7, 0.2, 1), 0.022),
                                   ("com", Rgba(0.05, 0.05, 0.05, 1), 0.026)):
            m.SetObject(f"{ROOT}/{name}", Cylinder(radius, 0.006), rgba)
            m.SetProperty(f"{ROOT}/{name}", "visible", False)
        vertices, faces = triangulate([sole_polygon_in_foot()], _Z_POINT - 0.001)
        m.SetTriangleMesh(f"{ROOT}/step_target", vertices, faces, Rgba(1.0, 0.6, 0.0, 0.7))
        m.SetProperty(f"{ROOT}/step_target", "visible", False)
        shaft = _ARROW_LENGTH * 0.8
        m.SetObject(f"{ROOT}/push/shaft", Cylinder(0.012, shaft), Rgba(0.95, 0.1, 0.6, 1))
        m.SetTransform(f"{ROOT}/push/shaft", RigidTransform([0, 0, shaft / 2]))
        m.SetObject(f"{ROOT}/push/head", Sphere(0.035), Rgba(0.95, 0.1, 0.6, 1))
        m.SetTransform(f"{ROOT}/push/head", RigidTransform([0, 0, _ARROW_LENGTH - 0.035]))
        m.SetProperty(f"{ROOT}/push", "visible", False)

    def _initialize(self, context) -> EventStatus:
        self._meshcat.Delete(ROOT)
        # From the front left and above: Meshcat's default view is too low to read the ground.
        self._meshcat.SetCameraPose(camera_in_world=[1.7, 1.3, 1.3], target_in_world=[0.15, 0.0, 0.3])
        self._region.reset()
        self._support.reset()
        self._last_stance = np.zeros(2)
        self._footprints = 0
        self._make_markers()
        self._made = True
        self._publish(context)
        return EventStatus.Succeeded()

    def _value(self, context, name: str) -> np.ndarray | None:
        port = self._in[name]
        return port.Eval(context) if port.HasValue(context) else None

    def _point(self, name: str, xy, t: float):
        path = f"{ROOT}/{name}"
        if xy is None or not np.all(np.isfinite(xy[:2])):
            self._meshcat.SetProperty(path, "visible", False, t)
            return
        self._meshcat.SetTransform(path, RigidTransform([xy[0], xy[1], _Z_POINT]), t)
        self._meshcat.SetProperty(path, "visible", True, t)

    def _publish(self, context) -> EventStatus:
        if not self._made:
            self._make_markers()
            self._made = True
        m = self._meshcat
        t = context.get_time()
        recording = self._recording
        for name in ("icp", "desired_cop", "measured_cop", "com"):
            self._point(name, self._value(context, name), t)

        region = self._value(context, "capture_region_vertices")
        self._region.draw(region_pieces(region) if region is not None else [], _Z_REGION, t, recording)

        x = self._value(context, "estimated_state")
        stance = self._value(context, "legs_in_stance")
        feet = None
        if x is not None and np.all(np.isfinite(x)):
            self._plant.SetPositionsAndVelocities(self._plant_context, x)
            feet = feet_state(self._plant, self._plant_context, self._feet)
        if feet is not None and stance is not None and np.any(stance > 0.5):
            S = support_polygon(feet.polygons, stance > 0.5)
            pieces = [shapely.get_coordinates(S.exterior)[:-1]] if not S.is_empty else []
            self._support.draw(pieces, _Z_SUPPORT, t, recording)
            for side in np.flatnonzero((stance > 0.5) & (self._last_stance < 0.5)):
                if t > 0:   # a touchdown, not the initial stance
                    path = f"{ROOT}/footprints/{self._footprints}"
                    vertices, faces = triangulate([feet.corners[side]], _Z_FOOTPRINT)
                    m.SetTriangleMesh(path, vertices, faces, Rgba(0.35, 0.35, 0.35, 0.6))
                    if recording:
                        m.SetProperty(path, "visible", False)
                        m.SetProperty(path, "visible", False, 0.0)
                    m.SetProperty(path, "visible", True, t)
                    self._footprints += 1
            self._last_stance = stance.copy()
        else:
            self._support.draw([], _Z_SUPPORT, t, recording)

        target = self._value(context, "step_target")
        if target is not None and np.all(np.isfinite(target)):
            m.SetTransform(f"{ROOT}/step_target", RigidTransform(RollPitchYaw(0, 0, target[2]),
                                                                 [target[0], target[1], 0.0]), t)
            m.SetProperty(f"{ROOT}/step_target", "visible", True, t)
        else:
            m.SetProperty(f"{ROOT}/step_target", "visible", False, t)

        force = self._value(context, "push_force")
        if force is not None and np.linalg.norm(force) > 1e-6 and x is not None and np.all(np.isfinite(x)):
            X = self._plant.EvalBodyPoseInWorld(self._plant_context, self._pelvis)
            tip = X.multiply(HIP_MIDPOINT_IN_PELVIS)
            d = force / np.linalg.norm(force)
            m.SetTransform(f"{ROOT}/push", arrow_pose(tip - _ARROW_LENGTH * d, d), t)
            m.SetProperty(f"{ROOT}/push", "visible", True, t)
        else:
            m.SetProperty(f"{ROOT}/push", "visible", False, t)
        return EventStatus.Succeeded()

    def set_recording(self, recording: bool) -> None:
        """Pool the changing shapes into the recording (True) or replace them live (False)."""
        self._recording = recording


def add_meshcat_overlay(builder, meshcat: Meshcat, plant: MultibodyPlant, params: OverlayParams,
                        sources: dict) -> MeshcatOverlay:
    """Adds a MeshcatOverlay named 'meshcat_overlay' to `builder` and connects each of its
    inputs to the output port of the same name in `sources` (name -> OutputPort), where
    there is one; the rest stay unconnected and are not drawn."""
    vertices = sources.get("capture_region_vertices")
    max_vertices = (vertices.size() - 1) // 2 if vertices is not None else 96
    overlay = builder.AddNamedSystem("meshcat_overlay", MeshcatOverlay(meshcat, plant, params, max_vertices))
    for i in range(overlay.num_input_ports()):
        port = overlay.get_input_port(i)
        if port.get_name() in sources:
            builder.Connect(sources[port.get_name()], port)
    return overlay


def replay_contents(html: str) -> tuple[set[str], dict[str, set[str]]]:
    """What a saved Meshcat replay (Meshcat.StaticHtml(), e.g. a run's replay.html) holds:
    the paths that have an object (set_object), and for each animated path the names of its
    tracks ('.visible', '.position', ...). Reads the msgpack commands the page embeds."""
    import base64
    import re

    import msgpack  # installed with distributed, a dependency

    objects, animated = set(), {}
    for blob in re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html):
        command = msgpack.unpackb(base64.b64decode(blob), raw=False, strict_map_key=False)
        if command.get("type") == "set_object":
            objects.add(command["path"])
        elif command.get("type") == "set_animation":
            for a in command["animations"]:
                animated.setdefault(a["path"], set()).update(t["name"] for t in a["clip"]["tracks"])
    return objects, animated
