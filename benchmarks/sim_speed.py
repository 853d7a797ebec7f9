"""Simulation speed (issues: foundation item 12, stance controller item 5, real time).

Prints, as medians of --runs runs, the real-time factor (simulated seconds per second) of:
the joint-PD test bed (diagrams/stand_pd*.yaml); the balance controller standing, balancing
on one leg and recovering from a push with everything in the loop (diagrams/stand.yaml,
balance.yaml, balance_push.yaml); the walking controller (diagrams/walk.yaml, everything in
the loop); each beside its floor, the same plant under Drake's C++ PidController on the
true state with no Python block in the loop. Then the cost per call of each Python
LeafSystem's periodic update or outputs, inside the sub-diagrams too.

Every figure is given twice: per wall-clock second and per CPU second of this process
(time.process_time). On a shared machine only the CPU figure compares versions; the wall
figure is what a user sees on a quiet one.

    python benchmarks/sim_speed.py [--runs 3] [--seconds 3] [--blocks-only] [--only NAME] [--in-sim]
"""

import argparse
import inspect
import pathlib
import statistics
import sys
import time
from dataclasses import dataclass

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))  # from any directory

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, PortDataType
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from m2v2.control.joint_pd import JointPd
from m2v2.experiments.runner import build_scenario_diagram, make_simulator
from m2v2.experiments.scenario import load_scenario
from m2v2.model import NUM_JOINTS, PELVIS, joint_position_indices, joint_velocity_indices, standing_state
from m2v2.robot.plant import add_plant

#: The repository's diagrams/, wherever this is run from.
DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"


@dataclass
class Speed:
    """Real-time factors of one run: per wall second and per CPU second; how it ended."""

    wall: float
    cpu: float
    note: str = ""


def _advance(simulator: Simulator, seconds: float) -> tuple[float, float]:
    simulator.Initialize()
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(seconds)
    return seconds / (time.perf_counter() - wall), seconds / (time.process_time() - cpu)


def rtf_python(path: pathlib.Path, seconds: float) -> Speed:
    """The scenario as `m2v2 simulate` builds it (logging included), for `seconds`."""
    scenario = load_scenario(path)
    built = build_scenario_diagram(scenario)
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    plant = built.station.plant
    wall, cpu = _advance(simulator, seconds)
    pelvis = plant.GetBodyByName(PELVIS, built.station.instance)
    z = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(context), pelvis).translation()[2]
    note = "up" if z > scenario.fall.pelvis_height_min else "FELL"
    if built.controller.HasOutputPort("steps_taken"):
        steps = built.controller.GetOutputPort("steps_taken").Eval(
            built.controller.GetMyContextFromRoot(context))[0]
        note += f", {int(steps)} step(s)"
    return Speed(wall, cpu, note)


def rtf_cpp_floor(path: pathlib.Path, seconds: float) -> Speed:
    """The scenario's plant alone under Drake's C++ PD (the joint-PD test bed's gains) on the
    true joint state: no SEA, sensors, estimator or Python block."""
    scenario = load_scenario(path)
    robot = scenario.robot
    builder = DiagramBuilder()
    handles = add_plant(builder, robot.plant, robot.model, robot.foot_contact, robot.ground)
    plant = handles.plant
    nx = plant.num_multibody_states()
    select = np.zeros((2 * NUM_JOINTS, nx))
    select[np.arange(NUM_JOINTS), joint_position_indices(plant, handles.instance)] = 1
    select[NUM_JOINTS + np.arange(NUM_JOINTS),
           plant.num_positions() + joint_velocity_indices(plant, handles.instance)] = 1
    gains = scenario.controller if isinstance(scenario.controller, JointPd) else JointPd()
    pid = builder.AddSystem(PidController(np.tile(gains.kp, 2), np.zeros(12), np.tile(gains.kd, 2)))
    sel = builder.AddSystem(MatrixGain(select))
    builder.Connect(plant.get_state_output_port(), sel.get_input_port())
    builder.Connect(sel.get_output_port(), pid.get_input_port_estimated_state())
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate(
        [scenario.initial.posture.joint_positions(), np.zeros(12)])))
    builder.Connect(desired.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    x0 = standing_state(plant, handles.instance, scenario.initial.posture,
                        scenario.initial.pelvis_xy, scenario.initial.yaw)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), x0)
    return Speed(*_advance(simulator, seconds))


def _leaves(diagram):
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from _leaves(system)
        else:
            yield system


def block_costs(path: pathlib.Path, at: float, calls: int = 2000) -> dict[str, float]:
    """Median CPU microseconds per call of each Python LeafSystem (its periodic discrete
    update, or all its outputs), with its inputs frozen at their values `at` s into the run."""
    scenario = load_scenario(path)
    built = build_scenario_diagram(scenario)
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(at)
    return {system.get_name(): _cost_of(system, system.GetMyContextFromRoot(context), calls)
            for system in _leaves(built.diagram)
            if isinstance(system, LeafSystem) and not type(system).__module__.startswith("pydrake")}


def _cost_of(system: LeafSystem, source, calls: int) -> float:
    """Median CPU microseconds per call of `system`'s periodic update (or outputs), with
    its inputs frozen at their values in `source` (its context inside the diagram)."""
    # A standalone context with the inputs frozen at their diagram values. Re-fixing one
    # vector input (and bumping the time) before every call invalidates every cache that
    # depends on the inputs, so each call really recomputes; the cost of that re-fixing
    # alone is measured and subtracted. (Re-fixing every input instead would deep-copy
    # the abstract ones, shapely polygons included, and drown the block in the noise.)
    sub = system.CreateDefaultContext()
    sub.SetTimeStateAndParametersFrom(source)
    system.FixInputPortsFrom(system, source, sub)
    t0 = sub.get_time()
    counter = [0]
    outputs = system.AllocateOutput()
    vector_inputs = [system.get_input_port(i) for i in range(system.num_input_ports())
                     if system.get_input_port(i).get_data_type() == PortDataType.kVectorValued
                     and system.get_input_port(i).HasValue(sub)]   # optional inputs may be unconnected
    poke = vector_inputs[0] if vector_inputs else None
    value = poke.Eval(sub).copy() if poke is not None else None

    def refix():
        counter[0] += 1
        sub.SetTime(t0 + counter[0] * 1e-12)
        if poke is not None:
            poke.FixValue(sub, value)
        else:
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
            start = time.process_time()
            for _ in range(calls // 5):
                fn()
            samples.append((time.process_time() - start) / (calls // 5) * 1e6)
        return statistics.median(samples)
    return max(0.0, timed(call) - timed(refix))


def in_sim_block_costs(path: pathlib.Path, seconds: float) -> tuple[float, dict[str, float]]:
    """(CPU us per tick of the whole run, {block class: exclusive CPU us per tick}) over
    `seconds` of the scenario, every method of every Python LeafSystem class timed while the
    simulation runs (nested calls, e.g. an input's upstream block, are subtracted from the
    caller). Unlike block_costs this sees the blocks as the simulator runs them, cache-cold
    among each other: about 2-3x their cost in a tight loop."""
    scenario = load_scenario(path)
    classes = {type(s) for s in _leaves(build_scenario_diagram(scenario).diagram)
               if isinstance(s, LeafSystem) and not type(s).__module__.startswith("pydrake")}
    totals: dict[str, float] = {}
    stack: list[list[float]] = []
    originals = []

    def timed(cls, name, f):
        def wrapper(*args, **kwargs):
            now = time.process_time()
            if stack:
                stack[-1][1] += now - stack[-1][0]
            frame = [now, 0.0]
            stack.append(frame)
            try:
                return f(*args, **kwargs)
            finally:
                now = time.process_time()
                frame[1] += now - frame[0]
                stack.pop()
                totals[cls.__name__] = totals.get(cls.__name__, 0.0) + frame[1]
                if stack:
                    stack[-1][0] = now
        return wrapper

    for cls in classes:   # before building: the callbacks are bound at construction
        for name, f in list(vars(cls).items()):
            if inspect.isfunction(f) and name.startswith("_") and not name.startswith("__"):
                originals.append((cls, name, f))
                setattr(cls, name, timed(cls, name, f))
    try:
        simulator = make_simulator(build_scenario_diagram(scenario))
        simulator.Initialize()
        start = time.process_time()
        simulator.AdvanceTo(seconds)
        cpu = time.process_time() - start
    finally:
        for cls, name, f in originals:
            setattr(cls, name, f)
    ticks = seconds / scenario.control_period
    return cpu / ticks * 1e6, {k: v / ticks * 1e6 for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}


SCENARIOS = (
    ("joint-PD test bed, discrete 1 ms", "stand_pd.yaml", None),
    ("joint-PD test bed, continuous RK3 0.1 ms", "stand_pd_continuous.yaml", None),
    ("balance controller, standing", "stand.yaml", None),
    ("balance controller, one leg", "balance.yaml", 3.0),
    ("balance controller, push recovery", "balance_push.yaml", 6.0),
    ("walking controller (walk.yaml)", "walk.yaml", None),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="simulated seconds (balance: at least 3; balance_push: all 6)")
    parser.add_argument("--blocks-only", action="store_true", help="only the per-block costs")
    parser.add_argument("--only", help="only the scenarios whose file name contains this")
    parser.add_argument("--in-sim", action="store_true",
                        help="only the blocks' exclusive CPU per tick inside a balance_push run "
                             "(or the --only NAME.yaml scenario's)")
    args = parser.parse_args()
    if args.in_sim:
        name = args.only if args.only and args.only.endswith(".yaml") else "balance_push.yaml"
        seconds = max(args.seconds, 6.0) if name == "balance_push.yaml" else args.seconds
        total, costs = in_sim_block_costs(DIAGRAMS / name, seconds)
        print(f"{name}, {seconds:g} s: {total:.0f} CPU us per tick ({1e3 / total:.2f}x real time"
              f" per CPU second); exclusive CPU us per tick of each Python block:")
        for block, us in costs.items():
            print(f"  {block:<28} {us:8.1f}")
        print(f"  {'everything else':<28} {total - sum(costs.values()):8.1f}  (Drake C++, loggers, pybind)")
        return
    if not args.blocks_only:
        print(f"real-time factor, median of {args.runs} runs: per wall second | per CPU second")
        print(f"{'scenario':<44} {'m2v2 (Python blocks)':>24}  {'C++ PD floor':>18}")
        for label, name, minimum in SCENARIOS:
            if args.only and args.only not in name:
                continue
            path = DIAGRAMS / name
            seconds = max(args.seconds, minimum or 0.0)
            runs = [rtf_python(path, seconds) for _ in range(args.runs)]
            floors = [rtf_cpp_floor(path, seconds) for _ in range(args.runs)]
            med = lambda xs, k: statistics.median(getattr(x, k) for x in xs)  # noqa: E731
            print(f"{label:<44} {med(runs, 'wall'):>9.2f}x |{med(runs, 'cpu'):>9.2f}x  "
                  f"{med(floors, 'wall'):>7.2f}x |{med(floors, 'cpu'):>7.2f}x  "
                  f"({seconds:g} s; {runs[0].note})")
    print_blocks(args.only)


def print_blocks(only: str | None = None) -> None:
    for title, name, at in (("joint-PD test bed", "stand_pd.yaml", 0.5),
                            ("balance controller on one leg", "balance.yaml", 2.5),
                            ("balance controller, recovery step", "balance_push.yaml", 3.7),
                            ("walking controller, mid step", "walk.yaml", 2.5)):
        if only and only not in name:
            continue
        costs = block_costs(DIAGRAMS / name, at=at)
        print(f"\nper-call CPU cost of each Python block, {title} ({name}), {at} s in, median us:")
        for block, us in costs.items():
            print(f"  {block:<28} {us:8.1f}")
        print(f"  {'total':<28} {sum(costs.values()):8.1f}")


if __name__ == "__main__":
    main()
