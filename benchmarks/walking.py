"""Walking figures of merit (Sec. 5.2, Fig. 16), on ground truth: average speed, steps without
a fall, heading and lateral drift, touchdown error, estimated vs true ICP, real-time factor.

    python benchmarks/walking.py [--scenario diagrams/walk.yaml] [--set YAML]... [--steps 100]

With --steps N the walk is lengthened (by overriding the command schedule) until N steps are
due at the commanded speed. Runs from any working directory. The paper's setting, the
continuous plant on fixed-step RK3 at 0.1 ms, is `--scenario diagrams/walk_continuous.yaml`
(~0.05-0.1x real time: a 30 s walk takes 5-12 min).
"""

import argparse
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not


def main() -> None:
    from m2v2.analysis.metrics import walking_metrics
    from m2v2.capturability.capture_region import omega0_of
    from m2v2.control.support_geometry import controller_plant
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    from m2v2.model import nominal_com_height

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(ROOT / "diagrams" / "walk.yaml"))
    parser.add_argument("--set", action="append", default=[], metavar="YAML", help="scenario override")
    parser.add_argument("--steps", type=int, help="lengthen the walk to about this many steps")
    parser.add_argument("--out", help="keep the run's logs and plots here")
    args = parser.parse_args()
    overrides = list(args.set)
    if args.steps:
        base = load_scenario(args.scenario, data=overrides)
        speed = max(k.speed for k in base.controller.commands.keyframes)
        step_time = 1.1          # s per step at the paper's gait, measured
        walk = args.steps * step_time
        overrides += [f"duration: {walk + 6.0}", "controller: !WalkingController {commands: {keyframes: ["
                      f"{{time: 0, speed: 0}}, {{time: 1.0, speed: 0}}, {{time: 1.01, speed: {speed}}}, "
                      f"{{time: {1.0 + walk}, speed: {speed}}}, {{time: {1.01 + walk}, speed: 0}}]}}}}"]
    scenario = load_scenario(args.scenario, data=overrides)
    result = run_scenario(scenario, out_dir=args.out, plots=args.out is not None)
    plant = controller_plant(scenario.robot.model)
    omega0 = omega0_of(nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), scenario.initial.posture))
    m = walking_metrics(result.logs, plant, omega0)
    print(result.summary())
    print(f"walking figures of merit ({pathlib.Path(args.scenario).name}, overrides: {overrides or 'none'}):")
    print(f"  steps without a fall       {m.steps}{'' if result.stood else ' (then fell)'}")
    print(f"  average forward speed      {m.average_speed:.3f} m/s over {m.walking_time:.1f} s "
          f"({m.distance:.2f} m)")
    print(f"  heading change / lateral   {m.heading_change:+.3f} rad ({m.heading_change * 57.3:+.1f} deg) / "
          f"{m.lateral_drift:+.3f} m")
    errors = [d.error for d in m.touchdowns]
    if errors:
        mean = sum(errors) / len(errors)
        print(f"  touchdown error            max {max(errors) * 100:.1f} cm, mean {mean * 100:.1f} cm")
    print(f"  estimated vs true ICP      {m.icp_error_rms * 100:.2f} cm RMS while walking")
    print(f"  real-time factor           {result.realtime_factor:.2f}")


if __name__ == "__main__":
    main()
