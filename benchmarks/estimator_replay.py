"""The estimator replayed offline on a run's logged sensors, against that run's ground truth.

A closed loop with the estimator in it is a poor place to study the estimator: its errors
change what the controller does, which changes the errors. Run the scenario once on the true
state with the control period as log period (the estimator still runs and its inputs are
logged), then replay the estimator -- as it is now, or with other parameters -- on exactly
the sensor samples the robot produced, and compare with the truth logged beside them:

    python -m m2v2 simulate diagrams/walk.yaml --set 'duration: 12' --set 'log_period: 0.001' \
        --set 'estimator: {use_ground_truth_state: true}' --out out/walk_truth
    python benchmarks/estimator_replay.py out/walk_truth [--set 'estimator: {state: {...}}']...

The replay feeds each input at the tick the estimator saw it (INPUTS); with the run's own
parameters it reproduces the logged estimate to ~2 mm of CoM, not to rounding (the logged
IMU samples and the ones the filter integrated differ slightly from the second tick on; we
did not find out why), printed as a check: small beside the errors it is used to study. Prints the ICP error (RMS,
95th percentile, max, and RMS per gait phase: double support, single support, the 0.1 s
after each touchdown) and the CoM velocity error.
"""

import argparse
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))  # from any directory

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import VectorLogSink

from m2v2.analysis.signal_logs import SignalLogs
from m2v2.control.support_geometry import controller_plant, feet_state
from m2v2.estimation.estimator import build_estimator
from m2v2.experiments.scenario import load_scenario
from m2v2.model import GRAVITY, standing_state

#: The estimator's inputs, the logged signals they are replayed from and the lag in ticks at
#: which the estimator saw them (the state machine's flags are its state of the tick before).
INPUTS = {"gyro": ("gyro", 0), "accel": ("accel", 0), "joint_state": ("joint_state", 0),
          "feet_in_contact": ("legs_in_stance", 1)}


class Playback(LeafSystem):
    """Outputs, at time t, row k - lag of `samples` for k = round(t / period) (clamped)."""

    def __init__(self, samples: np.ndarray, period: float, lag: int):
        super().__init__()
        self._samples, self._period, self._lag = samples, period, lag
        self.DeclareVectorOutputPort("y", samples.shape[1], self._calc)

    def _calc(self, context, output: BasicVector):
        k = int(round(context.get_time() / self._period)) - self._lag
        output.SetFromVector(self._samples[min(max(k, 0), len(self._samples) - 1)])


def replay(run_dir: pathlib.Path, overrides: list[str]) -> dict[str, np.ndarray]:
    """Runs the estimator of the run's scenario (with `overrides`) on its logged inputs; returns
    its outputs sampled at every tick."""
    scenario = load_scenario(run_dir / "scenario.yaml", data=overrides)
    logs = SignalLogs.load(run_dir / "logs.npz")
    period = scenario.control_period
    if abs(scenario.log_period - period) > 1e-12:
        sys.exit(f"{run_dir}: logged every {scenario.log_period:g} s; the replay needs every tick "
                 f"(run with --set 'log_period: {period:g}')")
    plant = controller_plant(scenario.robot.model)
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), scenario.initial.posture,
                        scenario.initial.pelvis_xy, scenario.initial.yaw)
    b = DiagramBuilder()
    est = b.AddSystem(build_estimator(plant, period, x0, scenario.estimator))
    for port, (signal, lag) in INPUTS.items():
        src = b.AddSystem(Playback(np.asarray(logs[signal], dtype=float), period, lag))
        b.Connect(src.get_output_port(), est.GetInputPort(port))
    sinks = {}
    for name in ("estimated_state", "com", "com_velocity"):
        sink = b.AddSystem(VectorLogSink(est.GetOutputPort(name).size(), period))
        b.Connect(est.GetOutputPort(name), sink.get_input_port())
        sinks[name] = sink
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(logs.t("gyro")[-1])
    ctx = sim.get_context()
    return {n: s.FindLog(ctx).data().T for n, s in sinks.items()}


def icp(com: np.ndarray, com_velocity: np.ndarray, z0: float) -> np.ndarray:
    return com[:, :2] + com_velocity[:, :2] / np.sqrt(GRAVITY / z0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=pathlib.Path)
    ap.add_argument("--set", action="append", default=[], metavar="YAML")
    ap.add_argument("--after", type=float, default=1.0, help="compare from this time on [s]")
    args = ap.parse_args()
    logs = SignalLogs.load(args.run_dir / "logs.npz")
    out = replay(args.run_dir, args.set)
    n = min(len(out["com"]), len(logs["com_true"]))
    t = logs.t("com_true")[:n]
    z0 = float(np.mean(logs["com_true"][:50, 2]))
    d = np.max(np.abs(out["com"][:n] - logs["com_estimated"][:n]))
    print(f"replay vs the run's own estimate: max CoM difference {d:.2e} m "
          "(~2e-3 with the run's estimator: see the docstring)")
    err = np.linalg.norm(icp(out["com"][:n], out["com_velocity"][:n], z0)
                         - icp(logs["com_true"][:n], logs["com_velocity_true"][:n], z0), axis=1)
    verr = np.linalg.norm(out["com_velocity"][:n, :2] - logs["com_velocity_true"][:n, :2], axis=1)
    w = t >= args.after
    stance = logs["legs_in_stance"][:n] > 0.5
    double = stance.all(axis=1)
    touchdown_t = t[1:][(stance[1:] & ~stance[:-1]).any(axis=1)]
    after_td = np.zeros(n, bool)
    for td in touchdown_t:
        after_td |= (t >= td) & (t < td + 0.1)

    def rms(mask):
        m = w & mask
        return float(np.sqrt(np.mean(err[m] ** 2))) if m.any() else float("nan")

    print(f"ICP error from {args.after:g} s: RMS {rms(np.ones(n, bool)) * 100:.2f} cm, "
          f"95 % {np.percentile(err[w], 95) * 100:.2f} cm, max {err[w].max() * 100:.2f} cm "
          f"(at {t[w][np.argmax(err[w])]:.3f} s)")
    print(f"  RMS double support {rms(double) * 100:.2f} cm, single support {rms(~double) * 100:.2f} cm, "
          f"0.1 s after touchdown {rms(after_td) * 100:.2f} cm ({len(touchdown_t)} touchdowns)")
    print(f"CoM velocity error RMS {np.sqrt(np.mean(verr[w] ** 2)):.3f} m/s, max {verr[w].max():.3f} m/s")
    # What the controller acts on is the ICP relative to the feet it stands on: a drift of the
    # whole estimate in the world (feet included) changes nothing it does.
    plant = controller_plant(load_scenario(args.run_dir / "scenario.yaml").robot.model)
    ctx = plant.CreateDefaultContext()
    icp_e = icp(out["com"][:n], out["com_velocity"][:n], z0)
    icp_t = icp(logs["com_true"][:n], logs["com_velocity_true"][:n], z0)
    rel = []
    for k in np.where(w & stance.any(axis=1))[0][::5]:
        feet = []
        for x in (out["estimated_state"][k], logs["plant_state"][k]):
            plant.SetPositionsAndVelocities(ctx, x)
            feet.append(feet_state(plant, ctx).reference[stance[k], :2].mean(axis=0))
        rel.append(np.linalg.norm((icp_e[k] - feet[0]) - (icp_t[k] - feet[1])))
    rel = np.array(rel)
    print(f"ICP relative to the stance feet: error RMS {np.sqrt(np.mean(rel ** 2)) * 100:.2f} cm, "
          f"max {rel.max() * 100:.2f} cm")
    zerr = np.abs(out["com"][:n, 2] - logs["com_true"][:n, 2])[w]
    print(f"CoM height error max {zerr.max() * 100:.2f} cm, at the end {zerr[-1] * 100:.2f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
