"""Model error in the simulated robot only: the plant the simulator integrates differs from the
nominal model the controller and estimator carry (m2v2.control.support_geometry keeps the
nominal one), as a real robot differs from its CAD model.

Every link's mass and rotational inertia are scaled by independent random factors, and the
pelvis centre of mass can be shifted. Drake has no setter for a body's default mass or
inertia before Finalize, so the error is applied to the model text: the URDF's <inertial>
elements are rewritten and the result parsed in place of the file.
"""

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from m2v2 import params as check
from m2v2.model import JOINT_NAMES, MODELS_DIR, PACKAGE_XML, PELVIS, ModelError, add_m2v2, resolve_model

#: Largest relative mass or inertia error accepted: a factor must stay well above zero.
_RELATIVE_MAX = 0.5
#: Largest pelvis CoM shift accepted per axis [m] (the pelvis is about 0.3 m across).
_SHIFT_MAX = 0.1


@dataclass
class ModelErrorParams:
    """How the simulated robot's inertial parameters differ from the nominal model.

    mass_error, inertia_error: each link's mass, and independently its rotational inertia
    about its CoM, is scaled by a factor drawn uniformly from [1 - e, 1 + e] (0: exact).
    seed: the draws' random seed (independent of the sensor-noise seed).
    pelvis_com_shift [m] (3): the pelvis CoM moved by this, in the pelvis frame.
    """

    mass_error: float = 0.0
    inertia_error: float = 0.0
    seed: int = 0
    pelvis_com_shift: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def validate(self, where: str = "robot.model_error") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.number(where, "mass_error", self.mass_error, lo=0.0, hi=_RELATIVE_MAX)
        check.number(where, "inertia_error", self.inertia_error, lo=0.0, hi=_RELATIVE_MAX)
        check.integer(where, "seed", self.seed, lo=0)
        check.vector(where, "pelvis_com_shift", self.pelvis_com_shift, 3)
        for i, v in enumerate(self.pelvis_com_shift):
            check.number(where, f"pelvis_com_shift[{i}]", v, lo=-_SHIFT_MAX, hi=_SHIFT_MAX)

    def is_zero(self) -> bool:
        """Whether this is the nominal model exactly."""
        return self.mass_error == 0 and self.inertia_error == 0 and not any(self.pelvis_com_shift)


def link_factors(links: list[str], error: ModelErrorParams) -> dict[str, tuple[float, float]]:
    """{link: (mass factor, inertia factor)}, drawn independently per link in file order, so
    one seed gives the same robot whatever else the scenario changes."""
    rng = np.random.default_rng(error.seed)
    draws = rng.uniform(-1.0, 1.0, size=(len(links), 2))
    return {name: (1.0 + error.mass_error * d[0], 1.0 + error.inertia_error * d[1])
            for name, d in zip(links, draws, strict=True)}


#: The namespace of Drake's URDF extensions (<drake:proximity_properties>, ...).
DRAKE_XMLNS = "http://drake.mit.edu"


def perturb_urdf(text: str, error: ModelErrorParams) -> str:
    """The URDF `text` with every link's <inertial> scaled as `error` says (see the class)."""
    # Written back with its own prefix: Drake's URDF parser matches the literal tag names
    # ("drake:proximity_properties"), and ElementTree would otherwise write "ns0:..." --
    # the simulated robot then lost its soles' stiffness, dissipation and friction.
    ET.register_namespace("drake", DRAKE_XMLNS)
    root = ET.fromstring(text)
    links = [link for link in root.iter("link") if link.find("inertial") is not None]
    factors = link_factors([link.get("name") for link in links], error)
    for link in links:
        inertial = link.find("inertial")
        a, b = factors[link.get("name")]
        mass = inertial.find("mass")
        mass.set("value", repr(float(mass.get("value")) * float(a)))
        inertia = inertial.find("inertia")
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if inertia.get(key) is not None:
                # A positive scale of the central inertia keeps it physically valid (the
                # triangle inequalities are homogeneous).
                inertia.set(key, repr(float(inertia.get(key)) * float(b)))
        if link.get("name") == PELVIS and any(error.pelvis_com_shift):
            origin = inertial.find("origin")
            if origin is None:
                origin = ET.SubElement(inertial, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
            if any(float(v) for v in (origin.get("rpy") or "0 0 0").split()):
                raise ModelError("the pelvis <inertial> frame is rotated; pelvis_com_shift assumes it is not")
            xyz = np.array([float(v) for v in (origin.get("xyz") or "0 0 0").split()]) + error.pelvis_com_shift
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    return ET.tostring(root, encoding="unicode")


def model_text(model: str) -> str:
    """The text of the model file `model` names (a package://m2v2/ URL or a path)."""
    resolved = resolve_model(model)
    if resolved.startswith("package://m2v2/"):
        return (MODELS_DIR / resolved[len("package://m2v2/"):]).read_text()
    return open(resolved).read()


def add_m2v2_with_error(plant: MultibodyPlant, model: str, error: ModelErrorParams | None) -> ModelInstanceIndex:
    """As m2v2.model.add_m2v2, with `error` applied to the parsed inertias (None or a zero
    error: the nominal model, parsed from its file as usual)."""
    if error is None or error.is_zero():
        return add_m2v2(plant, model)
    text = perturb_urdf(model_text(model), error)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    (instance,) = parser.AddModelsFromString(text, "urdf")
    for joint in JOINT_NAMES:
        if not plant.HasJointNamed(joint, instance):
            raise ModelError(f"model '{model}' has no joint '{joint}'")
    return instance

