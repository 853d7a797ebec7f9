"""Push it yourself: a scenario's closed loop paced at real time, with Meshcat controls (a push
button with impulse and direction sliders; for walking, speed and heading sliders) and the
overlays of m2v2.analysis.meshcat_overlay drawn live (`m2v2 interactive SCENARIO`).

The controls are LeafSystems that sample Meshcat's buttons and sliders into their discrete
state once per period, so the Diagram sees a push or a command change at a controller tick,
as it would a scheduled one (PushDisturbance's `commanded_force`, the walking controller's
`walking_command` input).
"""

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.framework import LeafSystem

from m2v2 import params as check
from m2v2.control.walking.controller import WalkingController

#: Control names as they appear in the Meshcat panel.
PUSH_BUTTON = "Push (space)"
PUSH_IMPULSE = "push impulse [N s]"
PUSH_DIRECTION = "push direction [deg] (0 = +x, 90 = +y)"
WALK_SPEED = "walking speed [m/s]"
WALK_HEADING = "walking heading [deg]"
STOP_BUTTON = "Stop"
RESET_BUTTON = "Reset"


@dataclass
class PushControlParams:
    """The push button's pulse: `duration` [s] (Sec. 5's pushes last 0.05-0.1 s), slider range
    `impulse_max` [N s] and the sliders' starting values."""

    duration: float = 0.1
    impulse_max: float = 40.0
    impulse: float = 15.0
    direction_deg: float = 0.0

    def validate(self, where: str = "push_controls") -> None:
        """Raises ValueError naming the bad field."""
        check.positive(where, "duration", self.duration)
        check.positive(where, "impulse_max", self.impulse_max)
        check.number(where, "impulse", self.impulse, lo=0.0, hi=self.impulse_max)
        check.number(where, "direction_deg", self.direction_deg, lo=-180.0, hi=180.0)


def push_force(impulse: float, direction_deg: float, duration: float) -> np.ndarray:
    """The constant horizontal force [N] (3, world) of a push of `impulse` [N s] over
    `duration` [s] toward world yaw `direction_deg` [deg] (0 = +x forward, 90 = +y left)."""
    a = math.radians(direction_deg)
    return impulse / duration * np.array([math.cos(a), math.sin(a), 0.0])


class PushButton(LeafSystem):
    """A Meshcat push button with impulse and direction sliders.

    Every `period` s (the controller's tick) it reads the button's click count; a new click
    starts a pulse of push_force(impulse, direction, duration) from that tick. State (discrete,
    5): clicks seen, pulse end time [s], force (3) [N]. Output `push_force_command` (3) [N,
    world]: the pulse's force while it lasts, else zero (for PushDisturbance's
    `commanded_force`).
    """

    def __init__(self, meshcat: Meshcat, period: float, params: PushControlParams = PushControlParams()):
        super().__init__()
        params.validate()
        self._meshcat, self._params = meshcat, params
        meshcat.AddButton(PUSH_BUTTON, "Space")
        meshcat.AddSlider(PUSH_IMPULSE, 0.0, params.impulse_max, 0.5, params.impulse)
        meshcat.AddSlider(PUSH_DIRECTION, -180.0, 180.0, 5.0, params.direction_deg)
        self._xd = self.DeclareDiscreteState(np.array([0.0, -np.inf, 0.0, 0.0, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # Clicks made before the run (or before a reset) are not pushes.
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclareVectorOutputPort("push_force_command", 3, self._output,
                                     prerequisites_of_calc={self.xd_ticket(), self.time_ticket()})

    def _initialize(self, context, discrete_state):
        discrete_state.set_value(self._xd, [self._meshcat.GetButtonClicks(PUSH_BUTTON), -np.inf, 0.0, 0.0, 0.0])

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value()
        clicks = self._meshcat.GetButtonClicks(PUSH_BUTTON)
        if clicks > x[0]:
            p = self._params
            force = push_force(self._meshcat.GetSliderValue(PUSH_IMPULSE),
                               self._meshcat.GetSliderValue(PUSH_DIRECTION), p.duration)
            discrete_state.set_value(self._xd, np.concatenate([[clicks, context.get_time() + p.duration], force]))

    def _output(self, context, output):
        x = context.get_discrete_state(self._xd).value()
        # The update at t sets the pulse for [t, t + duration): the same convention as the
        # scheduled pushes (PushDisturbance samples its input at each tick).
        output.SetFromVector(x[2:] if context.get_time() < x[1] - 1e-9 else np.zeros(3))


def toward(current: float, target: float, max_step: float) -> float:
    """`current` moved toward `target` by at most `max_step` (>= 0)."""
    return current + min(max(target - current, -max_step), max_step)


class WalkSliders(LeafSystem):
    """Meshcat sliders for the walking command (Sec. 4.3.2's v_des and walking direction).

    Every `period` s it samples the sliders into its state: the speed as set, the heading
    turned toward the slider's at most `heading_rate` [rad/s] (a slider jumps; the walking
    scenarios turn at 0.3 rad/s, diagrams/walk_turn.yaml). Output `walking_command` (2:
    speed [m/s], heading [rad], world yaw), for the walking controller's `walking_command`
    input (m2v2.control.walking.controller, built with command_input=True).
    """

    def __init__(self, meshcat: Meshcat, period: float, speed_max: float = 0.5, heading_rate: float = 0.3):
        super().__init__()
        check.positive("walk_sliders", "speed_max", speed_max)
        check.positive("walk_sliders", "heading_rate", heading_rate)
        self._meshcat = meshcat
        self._max_turn = heading_rate * period
        meshcat.AddSlider(WALK_SPEED, 0.0, speed_max, 0.01, 0.0)
        meshcat.AddSlider(WALK_HEADING, -180.0, 180.0, 5.0, 0.0)
        self._xd = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("walking_command", 2, lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._xd).value()), prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        heading = context.get_discrete_state(self._xd).value()[1]
        target = math.radians(self._meshcat.GetSliderValue(WALK_HEADING))
        discrete_state.set_value(self._xd, [self._meshcat.GetSliderValue(WALK_SPEED),
                                            toward(heading, target, self._max_turn)])


def interactive_controls(meshcat: Meshcat, scenario, push: PushControlParams = PushControlParams()):
    """The `controls` hook of runner.build_scenario_diagram for an interactive run: the push
    button, and for a walking controller the walking sliders, sampled at the control period."""

    def add(builder) -> dict:
        period = scenario.control_period
        ports = {"push_force_command": builder.AddNamedSystem(
            "push_button", PushButton(meshcat, period, push)).get_output_port()}
        if isinstance(scenario.controller, WalkingController):
            ports["walking_command"] = builder.AddNamedSystem(
                "walk_sliders", WalkSliders(meshcat, period)).get_output_port()
        return ports

    return add


def run_interactive(scenario, meshcat: Meshcat | None = None, duration: float | None = None,
                    report_period: float = 2.0, print_fn=print) -> None:
    """Runs `scenario` paced at real time (Simulator.set_target_realtime_rate(1)) with the
    Meshcat controls and overlays, until `duration` [s] of simulated time (default: until the
    Stop button). A fall stops the robot's clock; Reset starts the run again from the initial
    state. Says so after `report_period` s of wall time when the simulation cannot keep up
    with real time, then every 10 s at most.
    """
    from m2v2.experiments.runner import Outcome, _Monitor, build_scenario_diagram, make_simulator, set_initial_context

    meshcat = meshcat or Meshcat(MeshcatParams(host="localhost"))   # as the replays: this machine only
    built = build_scenario_diagram(scenario, meshcat, controls=interactive_controls(meshcat, scenario))
    meshcat.AddButton(STOP_BUTTON)
    meshcat.AddButton(RESET_BUTTON)
    simulator = make_simulator(built)
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()

    def reset():
        context.SetTime(0.0)
        built.diagram.SetDefaultContext(context)
        set_initial_context(built, context)
        simulator.Initialize()

    monitor = _Monitor(built)
    simulator.set_monitor(monitor.check_state)
    reset()
    print_fn(f"open {meshcat.web_url()} ; push with the '{PUSH_BUTTON}' button (or the space bar)"
             + (", steer with the walking sliders" if isinstance(scenario.controller, WalkingController) else ""))
    resets = meshcat.GetButtonClicks(RESET_BUTTON)
    wall0, sim0 = time.monotonic(), context.get_time()
    fallen = False
    while meshcat.GetButtonClicks(STOP_BUTTON) == 0:
        if duration is not None and context.get_time() >= duration - 1e-9:
            break
        if meshcat.GetButtonClicks(RESET_BUTTON) > resets:
            resets = meshcat.GetButtonClicks(RESET_BUTTON)
            monitor.outcome, fallen = Outcome.STOOD, False
            reset()
            wall0, sim0 = time.monotonic(), 0.0
            print_fn("reset")
        if fallen:
            time.sleep(0.05)
            continue
        target = context.get_time() + 0.05
        if duration is not None:
            target = min(target, duration)
        simulator.AdvanceTo(target)
        if monitor.time is not None and monitor.outcome != Outcome.STOOD:
            print_fn(f"{monitor.outcome.name.lower()} at t = {monitor.time:.2f} s ({monitor.detail}); "
                     f"press '{RESET_BUTTON}' to start again or '{STOP_BUTTON}' to quit")
            fallen, monitor.time = True, None
        wall = time.monotonic() - wall0
        if wall >= report_period:
            rate = (context.get_time() - sim0) / wall
            if rate < 0.9:
                print_fn(f"cannot keep up with real time: running at {rate:.2f}x at t = {context.get_time():.1f} s")
                report_period = max(report_period, 10.0)   # said once; then now and then
            wall0, sim0 = time.monotonic(), context.get_time()
    print_fn(f"stopped at t = {context.get_time():.2f} s")
