"""Push-recovery envelope (issue: balancing push recovery, Sec. 5.1; and while walking).

For each push direction and pulse length, bisects the largest impulse the controller recovers
from -- the robot is still up 2 s after the push -- and prints it beside the 3D-LIPM's own
1-step bound m omega0 d_1, with d_1 = r_max + l_max exp(-omega0 t_s) from the capture-region
parameters and the minimum swing time: how close the controller gets to its model's limit.
Built on the sweep machinery (m2v2.experiments.sweep): each bisection step is a sweep case,
run on local spawn processes or a Dask cluster; a rerun into the same --out replays finished
steps. Writes envelope.csv (direction_deg, duration, recovered, fell, resolution) and
envelope_polar.png to --out.

    python benchmarks/push_recovery.py [--task balance|walk] [--workers 2 | --dask ADDRESS]
        [--iterations 6] [--high 80] [--directions 0,-30,-60,-90] [--durations 0.05,0.1]

Directions in degrees in the ground plane: 0 forward, -90 to the robot's right (toward the
lifted leg when balancing on the left one). Walking pushes land at --walk-push-time.
"""

import argparse
import csv
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

TASKS = {"balance": ROOT / "diagrams" / "balance_push.yaml", "walk": ROOT / "diagrams" / "walk.yaml"}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=tuple(TASKS), default="balance")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    where.add_argument("--dask", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--iterations", type=int, default=6, help="bisection steps (resolution high / 2^n)")
    parser.add_argument("--high", type=float, default=80.0, help="upper end of the search [N s]")
    parser.add_argument("--directions", default="0,-30,-60,-90", help="push directions [deg], comma-separated")
    parser.add_argument("--durations", default="0.05,0.1", help="pulse lengths [s], comma-separated")
    parser.add_argument("--walk-push-time", type=float, default=6.0,
                        help="walking: when the push starts [s] (the gait's phase there is what it is)")
    parser.add_argument("--set", action="append", default=[], metavar="YAML", help="scenario override (repeatable)")
    parser.add_argument("--out", default=None, help="output folder (default: out/envelope_<task>)")
    args = parser.parse_args(argv)

    from m2v2.experiments.envelope import bisect_envelopes, envelope_rows, lipm_one_step_bound, plot_envelope_polar
    from m2v2.experiments.scenario import load_scenario
    base = TASKS[args.task]
    overrides = list(args.set)
    if args.task == "walk":
        # The walking scenario has no push of its own: give it one in mid-gait, and stop the
        # run 2 s after it rather than at the end of the walk.
        overrides.append(f"pushes: [{{start: {args.walk_push_time!r}, duration: 0.1, impulse: 1.0}}]")
    out = pathlib.Path(args.out or ROOT / "out" / f"envelope_{args.task}")
    directions = [float(d) for d in args.directions.split(",")]
    durations = [float(d) for d in args.durations.split(",")]
    searches = bisect_envelopes(base, directions, durations, out, high=args.high, iterations=args.iterations,
                                overrides=overrides, workers=args.workers, dask=args.dask)
    rows = envelope_rows(searches)
    with open(out / "envelope.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    scenario = load_scenario(base, data=overrides)
    bound, model = (lipm_one_step_bound(scenario) if hasattr(scenario.controller, "capture_region")
                    else (math.nan, {}))
    polar = plot_envelope_polar(rows, bound, out / "envelope_polar.png",
                                f"{args.task} push-recovery envelope [N s] (0° forward, 90° left)")
    res = args.high / 2 ** args.iterations
    print(f"push recovery, {args.task} ({base.relative_to(ROOT)}), bisection resolution {res:.2f} N s")
    if model:
        print(f"3D-LIPM 1-step bound m*omega0*d_1 = {bound:.1f} N s  (m = {model['m']:.3f} kg, "
              f"omega0 = {model['omega0']:.3f} 1/s, r_max = {model['r_max']:.3f} m, l_max = {model['l_max']:.2f} m, "
              f"t_s = {model['t_s']:.2f} s, d_1 = {model['d1']:.3f} m)")
    print(f"{'direction':>10} {'pulse':>7} {'largest recovered':>18} {'of bound':>9}")
    for r in rows:
        print(f"{r['direction_deg']:>8.0f}° {r['duration']:>6.2f}s {r['recovered']:>15.1f} Ns "
              f"{r['recovered'] / bound:>8.0%}")
    print(f"wrote {out / 'envelope.csv'} and {polar}")


if __name__ == "__main__":
    main()
