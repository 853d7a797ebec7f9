"""Closed loop, stepping stones (Sec. 5.2, Fig. 21): two groups of three stones over a pit,
crossed start to stop with the SEA model, sensor noise and the estimator in the loop, every
touchdown on its stone."""

from m2v2.analysis.stepping_stones import stepping_stone_metrics
from m2v2.control.gait import ControllerState
from m2v2.control.support_geometry import controller_plant
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS

COURSE = "terrain: !SteppingStones {generator: {seed: 1, groups: 2, end_pad: [1.5, 0.6]}}"
STOP = ("controller: !WalkingController {footstep: {step_time_gain: 1.0}, commands: {keyframes: ["
        "{time: 0, speed: 0}, {time: 1.0, speed: 0}, {time: 1.01, speed: 0.35}, {time: 9.5, speed: 0.35}, "
        "{time: 9.51, speed: 0}]}}")


def test_crosses_two_groups_of_three_stones_and_stops_on_the_end_pad():
    scenario = load_scenario(DIAGRAMS / "stepping_stones.yaml", data=[COURSE, STOP, "duration: 11.5"])
    result = run_scenario(scenario)
    assert result.stood, result.summary()
    m = stepping_stone_metrics(result.logs, controller_plant(), scenario.terrain, result.stood)
    print(f"stepping stones: {len(m.touchdowns)} touchdowns, overhang max {m.overhang_max * 100:.1f} %, "
          f"stones reached {m.stones_reached}/6, crossed {m.crossed}")
    assert m.stones_reached == 6 and m.crossed
    assert m.overhang_max <= 0.10
    assert result.logs["controller_state"][-1, 0] == ControllerState.STOP_IN_DOUBLE_SUPPORT
