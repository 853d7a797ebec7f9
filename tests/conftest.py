"""Shared fixtures: scenarios shortened for the suite."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIAGRAMS = ROOT / "diagrams"


@pytest.fixture(scope="session")
def feet():
    """FeetState of M2V2 standing in the nominal posture, soles on the ground (the controller's
    own plant): the feet a block test fixes on its `feet` input."""
    from m2v2.control.support_geometry import controller_plant, feet_state
    from m2v2.model import Posture, standing_state
    plant = controller_plant()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x0)
    return feet_state(plant, ctx)


def stepping_on_the_left(calc, feet):
    """A context of the walking footstep calculator `calc` mid swing on the left foot at
    0.3 m/s straight ahead, the capture region a 2 m square (nothing to move the step)."""
    from pydrake.common.value import AbstractValue
    from shapely.geometry import box

    from m2v2.model import Side
    ctx = calc.CreateDefaultContext()
    calc.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    calc.GetInputPort("support_side").FixValue(ctx, [float(Side.LEFT)])
    calc.GetInputPort("stepping").FixValue(ctx, [1.0])
    calc.GetInputPort("walking_command").FixValue(ctx, [0.3, 0.0])
    calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(box(-1, -1, 1, 1)))
    return ctx


def push(start: float, impulse: float, direction, duration: float = 0.1) -> str:
    """A scenario override (YAML text) replacing the pushes with one push at the hips."""
    d = ", ".join(f"{float(c):g}" for c in (*direction, 0.0)[:3])
    return f"pushes: [{{start: {start:g}, duration: {duration:g}, impulse: {impulse:g}, direction: [{d}]}}]"


# The suite runs the property tests on a fixed set of examples, so that a run of it passes or
# fails the same way on every machine (CI's included, whatever it sets in the environment);
# M2V2_EXPLORE=1 draws new examples instead, to hunt for counterexamples (and
# benchmarks/fuzz_capture_region.py searches 10,000 inputs per property).
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("fixed", derandomize=True, print_blob=True)
settings.register_profile("explore", print_blob=True)
settings.load_profile("explore" if os.environ.get("M2V2_EXPLORE") else "fixed")
