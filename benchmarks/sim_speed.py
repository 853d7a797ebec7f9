"""Simulation speed (issues: foundation item 12, stance controller item 5).

Prints, as medians of --runs runs: the real-time factor of the joint-PD test bed
(diagrams/stand_pd*.yaml) on the discrete and the continuous plant beside the same robot
under Drake's C++ PidController on the true state with no Python block in the loop (the
floor); the real-time factor of the balance controller standing and balancing on one leg
(diagrams/stand.yaml, diagrams/balance.yaml); and the cost per call of each Python
LeafSystem's periodic update or output, inside the controller sub-diagram too.

    python benchmarks/sim_speed.py [--runs 3] [--seconds 3] [--blocks-only]
"""

import argparse
import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from m2v2.model import NUM_JOINTS, joint_position_indices, joint_velocity_indices
from m2v2.robot.plant import add_plant
from m2v2.experiments.scenario import load_scenario
from m2v2.experiments.runner import build_scenario_diagram, run_scenario


def rtf_python(path: str, seconds: float) -> float:
    scenario = load_scenario(path)
    scenario.duration = seconds
    result = run_scenario(scenario)
    assert result.outcome == "stood", result.summary()
    return result.realtime_factor


def rtf_cpp_floor(path: str, seconds: float) -> float:
    """The plant alone under Drake's C++ PD on the true joint state (no SEA, sensors, estimator)."""
    scenario = load_scenario(path)
    builder = DiagramBuilder()
    handles = add_plant(builder, scenario.plant, scenario.model, scenario.foot_contact, scenario.ground)
    plant = handles.plant
    nx = plant.num_multibody_states()
    select = np.zeros((2 * NUM_JOINTS, nx))
    select[np.arange(NUM_JOINTS), joint_position_indices(plant, handles.instance)] = 1
    select[NUM_JOINTS + np.arange(NUM_JOINTS),
           plant.num_positions() + joint_velocity_indices(plant, handles.instance)] = 1
    gains = scenario.joint_pd
    pid = builder.AddSystem(PidController(np.tile(gains.kp, 2), np.zeros(12), np.tile(gains.kd, 2)))
    sel = builder.AddSystem(MatrixGain(select))
    builder.Connect(plant.get_state_output_port(), sel.get_input_port())
    builder.Connect(sel.get_output_port(), pid.get_input_port_estimated_state())
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate(
        [scenario.initial.posture.joint_positions(), np.zeros(12)])))
    builder.Connect(desired.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), plant.get_actuation_input_port())
    diagram = builder.Build()
    built = build_scenario_diagram(scenario)  # only for the initial state
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                                    built.initial_state)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return seconds / (time.perf_counter() - start)


def _leaves(diagram):
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from _leaves(system)
        else:
            yield system


def block_costs(path: str, calls: int = 2000, at: float = 0.5) -> dict[str, float]:
    """Median microseconds per call of each Python LeafSystem, at a state `at` s into the run."""
    scenario = load_scenario(path)
    built = build_scenario_diagram(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    built.plant.plant.SetPositionsAndVelocities(built.plant.plant.GetMyMutableContextFromRoot(context),
                                                built.initial_state)
    simulator.AdvanceTo(at)
    costs = {}
    for system in _leaves(built.diagram):
        if not isinstance(system, LeafSystem) or type(system).__module__.startswith("pydrake"):
            continue
        # A standalone context with the inputs frozen at their diagram values. Re-fixing the
        # inputs and bumping the time before every call invalidates every cache, so each call
        # really recomputes; the cost of that re-fixing alone is measured and subtracted.
        source = system.GetMyContextFromRoot(context)
        sub = system.CreateDefaultContext()
        sub.SetTimeStateAndParametersFrom(source)
        t0 = sub.get_time()
        counter = [0]
        outputs = system.AllocateOutput()

        def refix():
            counter[0] += 1
            sub.SetTime(t0 + counter[0] * 1e-12)
            system.FixInputPortsFrom(system, source, sub)

        if system.num_discrete_state_groups() > 0:
            def call():
                refix()
                system.EvalUniquePeriodicDiscreteUpdate(sub)
        else:
            def call():
                refix()
                system.CalcOutput(sub, outputs)

        def timed(fn):
            samples = []
            for _ in range(5):
                start = time.perf_counter()
                for _ in range(calls // 5):
                    fn()
                samples.append((time.perf_counter() - start) / (calls // 5) * 1e6)
            return statistics.median(samples)
        costs[system.get_name()] = max(0.0, timed(call) - timed(refix))
    return costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--blocks-only", action="store_true", help="only the per-block costs")
    args = parser.parse_args()
    if args.blocks_only:
        print_blocks()
        return
    print(f"standing scenario, {args.seconds:g} s simulated, median of {args.runs} runs")
    print(f"{'plant':<40} {'m2v2 (Python blocks)':>22} {'C++ PD floor':>14}")
    for label, path in (("discrete 1 ms, lagged, point contact", "diagrams/stand_pd.yaml"),
                        ("continuous RK3 fixed 0.1 ms, point", "diagrams/stand_pd_continuous.yaml")):
        py = statistics.median(rtf_python(path, args.seconds) for _ in range(args.runs))
        floor = statistics.median(rtf_cpp_floor(path, args.seconds) for _ in range(args.runs))
        print(f"{label:<40} {py:>20.2f}x {floor:>13.2f}x")
    for label, path in (("balance controller, standing (stand.yaml)", "diagrams/stand.yaml"),
                        ("balance controller, one leg (balance.yaml)", "diagrams/balance.yaml")):
        seconds = max(args.seconds, 3.0) if "balance" in path else args.seconds
        py = statistics.median(rtf_python(path, seconds) for _ in range(args.runs))
        print(f"{label:<40} {py:>20.2f}x {'':>14} ({seconds:g} s)")
    print_blocks()


def print_blocks() -> None:
    for title, path, at in (("joint-PD test bed (stand_pd.yaml)", "diagrams/stand_pd.yaml", 0.5),
                            ("balance controller on one leg (balance.yaml)", "diagrams/balance.yaml", 2.5)):
        print(f"\nper-call cost of each Python block, {title}, {at} s in, median us:")
        for name, us in block_costs(path, at=at).items():
            print(f"  {name:<28} {us:8.1f}")


if __name__ == "__main__":
    main()
