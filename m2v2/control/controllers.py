"""The controller types a scenario can choose, registered in one place.

A controller type is a params dataclass (its YAML tag is the class name, as in Drake's
hardware_sim: `controller: !BalanceController {...}`) and a builder that turns it into a
System. A new controller is a new dataclass and its builder, added to CONTROLLERS; the
scenario's `controller` union and the runner follow from that table.

Every built controller has the input ports it needs among
  `estimated_state` ([q; v] of the plant layout), `com` (3) [m], `com_velocity` (3) [m/s]
  (from the estimator, or ground truth behind the debug switch), and `joint_state` (24, the
  encoders),
and the output `desired_torque` (12) [N m]; an optional `legs_in_stance` (2) output tells the
estimator which feet are in contact (both, if the controller has none). Every other vector
output is logged under its port name.
"""

from __future__ import annotations

import typing
from collections.abc import Callable
from dataclasses import dataclass

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import System

from m2v2.control.balance.controller import BalanceController, build_balance_controller
from m2v2.control.joint_pd import JointPd, JointPdController
from m2v2.control.walking.controller import WalkingController, build_walking_controller
from m2v2.control.zmp.controller import ZmpPreviewController, build_zmp_preview_controller
from m2v2.model import Posture


@dataclass(frozen=True)
class ControllerSetup:
    """What every controller builder is given besides its own parameters: the controller's
    own MultibodyPlant of M2V2 (never the simulated one), its tick [s], the nominal
    standing posture, and whether commands come from input ports."""

    plant: MultibodyPlant
    period: float
    posture: Posture
    #: Commands come in through input ports (`walking_command`) instead of the params'
    #: schedule: an interactive run's sliders drive them.
    command_inputs: bool = False
    #: What the controller knows of the terrain (Sec. 5.2: exact knowledge of the stones),
    #: the scenario's own m2v2.terrain object; None is flat ground.
    terrain: object = None


Builder = Callable[[typing.Any, ControllerSetup], System]

#: Controller type -> builder. The first entry is the default controller of a scenario.
CONTROLLERS: dict[type, Builder] = {
    JointPd: lambda p, s: JointPdController(s.posture.joint_positions(), s.period, p),
    BalanceController: lambda p, s: build_balance_controller(s.plant, s.period, s.posture, p),
    WalkingController: lambda p, s: build_walking_controller(s.plant, s.period, s.posture, p,
                                                             command_input=s.command_inputs,
                                                             terrain=s.terrain),
    ZmpPreviewController: lambda p, s: build_zmp_preview_controller(s.plant, s.period, s.posture, p),
}

#: The scenario's `controller` field: one of the registered types, chosen by YAML tag.
ControllerParams = typing.Union[tuple(CONTROLLERS)]  # noqa: UP007 (a runtime-built union)


def build_controller(params, setup: ControllerSetup) -> System:
    """Builds the controller `params` describes; its name is 'controller'."""
    try:
        builder = CONTROLLERS[type(params)]
    except KeyError:
        raise ValueError(f"controller: {type(params).__name__} is not a registered controller type "
                         f"({', '.join(t.__name__ for t in CONTROLLERS)})") from None
    system = builder(params, setup)
    system.set_name("controller")
    return system
