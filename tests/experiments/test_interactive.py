"""`m2v2 interactive`'s controls, driven through Meshcat's API (sliders) and its websocket
(button clicks, as a browser sends them): the push and the walking command reach the Diagram."""

import asyncio
import math
import time

import msgpack
import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from tornado.websocket import websocket_connect

from m2v2.experiments.interactive import (
    PUSH_BUTTON,
    PUSH_DIRECTION,
    PUSH_IMPULSE,
    WALK_HEADING,
    WALK_SPEED,
    PushButton,
    PushControlParams,
    WalkSliders,
    interactive_controls,
    push_force,
    run_interactive,
    toward,
)
from m2v2.experiments.runner import build_scenario_diagram
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS


def click(meshcat: Meshcat, name: str) -> None:
    """Clicks button `name` as a browser does (a msgpack message on Meshcat's websocket) and
    waits until Meshcat has counted it."""
    before = meshcat.GetButtonClicks(name)

    async def send():
        ws = await websocket_connect(meshcat.ws_url())
        await ws.write_message(msgpack.packb({"type": "button", "name": name}), binary=True)
        deadline = time.monotonic() + 30.0
        while meshcat.GetButtonClicks(name) == before and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        ws.close()

    asyncio.run(send())
    assert meshcat.GetButtonClicks(name) == before + 1


@pytest.fixture
def meshcat():
    return Meshcat(MeshcatParams(host="localhost"))


def test_push_force_of_the_sliders():
    np.testing.assert_allclose(push_force(20.0, 90.0, 0.1), [0.0, 200.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(push_force(10.0, 180.0, 0.05), [-200.0, 0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="push_controls.duration"):
        PushControlParams(duration=0.0).validate()


def test_push_button_port(meshcat):
    """Clicks before the run are not pushes; a click during it is one pulse of the sliders'
    impulse and direction, from the next tick for `duration`."""
    builder = DiagramBuilder()
    button = builder.AddSystem(PushButton(meshcat, 0.001, PushControlParams(duration=0.1)))
    diagram = builder.Build()
    click(meshcat, PUSH_BUTTON)                       # before the run
    simulator = Simulator(diagram)
    simulator.Initialize()
    context = button.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(0.05)
    np.testing.assert_array_equal(button.get_output_port().Eval(context), np.zeros(3))
    meshcat.SetSliderValue(PUSH_IMPULSE, 12.0)
    meshcat.SetSliderValue(PUSH_DIRECTION, -90.0)
    click(meshcat, PUSH_BUTTON)
    simulator.AdvanceTo(0.06)
    np.testing.assert_allclose(button.get_output_port().Eval(context), [0.0, -120.0, 0.0], atol=1e-9)
    simulator.AdvanceTo(0.2)
    np.testing.assert_array_equal(button.get_output_port().Eval(context), np.zeros(3))


def test_walk_sliders_port(meshcat):
    builder = DiagramBuilder()
    sliders = builder.AddSystem(WalkSliders(meshcat, 0.001))
    simulator = Simulator(builder.Build())
    context = sliders.GetMyContextFromRoot(simulator.get_context())
    meshcat.SetSliderValue(WALK_SPEED, 0.25)
    meshcat.SetSliderValue(WALK_HEADING, 45.0)
    simulator.AdvanceTo(1.0)     # the speed at once, the heading at 0.3 rad/s
    np.testing.assert_allclose(sliders.get_output_port().Eval(context), [0.25, 0.3], atol=1e-3)
    simulator.AdvanceTo(3.0)
    np.testing.assert_allclose(sliders.get_output_port().Eval(context), [0.25, math.pi / 4])
    assert toward(0.0, -1.0, 0.25) == -0.25 and toward(0.9, 1.0, 0.25) == 1.0


def test_the_push_and_the_walking_command_reach_the_walking_diagram(meshcat):
    scenario = load_scenario(DIAGRAMS / "walk.yaml", data=["duration: 0.4"])
    built = build_scenario_diagram(scenario, meshcat, controls=interactive_controls(meshcat, scenario))
    assert built.controller.HasInputPort("walking_command")
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant = built.station.plant
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), built.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(0.1)
    meshcat.SetSliderValue(WALK_SPEED, 0.3)
    meshcat.SetSliderValue(WALK_HEADING, 30.0)
    meshcat.SetSliderValue(PUSH_IMPULSE, 5.0)
    meshcat.SetSliderValue(PUSH_DIRECTION, 90.0)
    click(meshcat, PUSH_BUTTON)
    simulator.AdvanceTo(0.3)
    logs = built.logger.read(context)
    command = logs["walking_command"]
    t = logs.t("walking_command")
    np.testing.assert_allclose(command[t < 0.1], 0.0)
    after = t > 0.11
    np.testing.assert_allclose(command[after, 0], 0.3)                   # the speed slider's
    turning = np.diff(command[after, 1]) / np.diff(t[after])
    np.testing.assert_allclose(turning, 0.3, rtol=1e-6)                   # toward 30 deg at 0.3 rad/s
    force = logs["push_force"]                          # what the plant was pushed with
    pushed = np.linalg.norm(force, axis=1) > 0
    assert pushed.any()
    np.testing.assert_allclose(force[pushed], np.tile([0.0, 50.0, 0.0], (pushed.sum(), 1)), atol=1e-9)
    dt = np.diff(logs.t("push_force")).mean()
    assert pushed.sum() * dt == pytest.approx(0.1, abs=2 * dt)   # one 0.1 s pulse: 5 N s
    # An interactive run draws the overlays live.
    assert built.overlay is not None


def test_run_interactive_stops_at_its_duration(meshcat):
    lines = []
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data=["duration: 1.0"])
    run_interactive(scenario, meshcat, duration=0.05, print_fn=lines.append)
    assert lines[0].startswith("open http://")
    assert lines[-1] == "stopped at t = 0.05 s"
