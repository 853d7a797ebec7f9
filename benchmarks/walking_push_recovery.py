"""Push-recovery envelope while walking (issue: push recovery while walking, item 4).

For pushes outward (+y, toward the swinging left leg), inward (-y, toward the stance leg),
forward and backward, 0.05 s long at the hip midpoint, at 20, 45 and 70 % of a left swing and
in the double support before it, bisects the largest impulse after which the robot is still up
`--settle` s (3 s: about three steps) after the push. The push times come from one unpushed
run of the same scenario (the gait is deterministic up to the push): the first left swing
that starts after --after s, and the loading phase before it (the push lands at its middle).
Built on m2v2.experiments.envelope (one sweep case per bisection step; a rerun into the same
--out replays finished steps). Prints the table and writes walking_envelope.csv to --out.

    python benchmarks/walking_push_recovery.py [--workers 1] [--high 32] [--iterations 5]
        [--directions outward,inward,forward,backward] [--phases 0.2,0.45,0.7,ds]
        [--probes 8,12,16,20,24] [--set YAML]... [--out DIR]

Resolution high / 2^iterations (32 / 2^5 = 1 N s). The bisection assumes that recovery is
monotonic in the impulse; --probes (8, 12, 16, 20 and 24 N s) are also run in every cell
below its edge where the bisection did not run them, and the column "fell below" lists those
that fell (such a cell's edge overstates it: on the r_max region outward 8 and 12 N s at 45 %
fell under an edge of 27).
"""

import argparse
import csv
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

# The pushed walk's scenario (the paper's gait, the walking estimator settings), its pushes
# replaced by the one under test.
BASE = ROOT / "diagrams" / "walk_push.yaml"
#: Push directions [deg] in the ground plane for a left swing (the right foot in stance).
DIRECTIONS = {"outward": 90.0, "inward": -90.0, "forward": 0.0, "backward": 180.0}
#: The paper's walking pushes and the IHMC descendant's tested ones (on M2V2's mass) [N s].
REFERENCE = {"outward": "paper 15; IHMC ~26", "inward": "IHMC ~13", "forward": "IHMC ~35",
             "backward": "IHMC ~35"}


def swing_timing(base, overrides, after: float) -> dict:
    """Push times [s] of one unpushed run: {'0.2': ..., 'ds': ...} from the first left swing
    starting after `after` s (its start and touchdown) and the loading phase before it."""
    from m2v2.analysis.metrics import first_state_window
    from m2v2.control.gait import ControllerState
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    loading = ControllerState.RIGHT_LOADING_LEFT_PRE_SWING
    scenario = load_scenario(base, data=[*overrides, "pushes: []", f"duration: {after + 3.0!r}"])
    logs = run_scenario(scenario, plots=False).logs
    swing = first_state_window(logs, ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING, after)
    if swing is None:
        raise SystemExit(f"no left swing after {after} s in the unpushed run")
    t, s = logs.t("controller_state"), logs["controller_state"][:, 0].astype(int)
    i0 = int(np.searchsorted(t, swing[0]))
    j0 = max(j for j in range(i0) if s[j] == loading and (j == 0 or s[j - 1] != loading))
    return {"start": swing[0], "touchdown": swing[1], "loading": float(t[j0])}


def push_time(timing: dict, phase: str) -> float:
    """When the push starts [s] for `phase` ('ds' or a fraction of the swing)."""
    if phase == "ds":
        return 0.5 * (timing["loading"] + timing["start"])
    return timing["start"] + float(phase) * (timing["touchdown"] - timing["start"])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, help="local processes (default 1: the machine is shared)")
    where.add_argument("--dask", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--iterations", type=int, default=5, help="bisection steps (resolution high / 2^n)")
    parser.add_argument("--high", type=float, default=32.0, help="upper end of the search [N s]")
    parser.add_argument("--directions", default=",".join(DIRECTIONS),
                        help="comma-separated, of " + ", ".join(DIRECTIONS))
    parser.add_argument("--phases", default="0.2,0.45,0.7,ds", help="fractions of the swing, or ds (double support)")
    parser.add_argument("--after", type=float, default=3.5, help="push in the first left swing after this [s]")
    parser.add_argument("--settle", type=float, default=3.0, help="still up this long after the push [s]")
    parser.add_argument("--set", action="append", default=[], metavar="YAML", help="scenario override (repeatable)")
    parser.add_argument("--out", default=None, help="output folder (default: out/walking_push_recovery)")
    parser.add_argument("--probes", default="8,12,16,20,24",
                        help="impulses [N s] also tried below each edge, to check monotonicity (the bisection "
                             "halves from --high and never tries them); empty: none")
    args = parser.parse_args(argv)

    from m2v2.experiments.envelope import bisect_envelopes, envelope_rows, probe_below
    out = pathlib.Path(args.out or ROOT / "out" / "walking_push_recovery")
    out.mkdir(parents=True, exist_ok=True)
    names = [d.strip() for d in args.directions.split(",")]
    unknown = [d for d in names if d not in DIRECTIONS]
    if unknown:
        raise SystemExit(f"--directions: unknown {', '.join(unknown)} (expected {', '.join(DIRECTIONS)})")
    phases = [p.strip() for p in args.phases.split(",")]
    try:
        probes = [float(j) for j in args.probes.split(",") if j.strip()]
    except ValueError:
        raise SystemExit(f"--probes: expected comma-separated impulses in N s, got {args.probes!r}") from None
    timing = swing_timing(BASE, args.set, args.after)
    print(f"unpushed run: left swing {timing['start']:.3f}-{timing['touchdown']:.3f} s, "
          f"loading from {timing['loading']:.3f} s")
    rows = []
    for phase in phases:
        start = push_time(timing, phase)
        overrides = [*args.set, f"pushes: [{{start: {start!r}, duration: 0.05, impulse: 1.0}}]"]
        searches = bisect_envelopes(BASE, [DIRECTIONS[d] for d in names], [0.05], out / f"phase_{phase}",
                                    high=args.high, iterations=args.iterations, overrides=overrides,
                                    settle=args.settle, workers=args.workers, dask=args.dask)
        fell_below = probe_below(BASE, searches, probes, out / f"phase_{phase}", overrides=overrides,
                                 settle=args.settle, workers=args.workers, dask=args.dask)
        for name, r, below in zip(names, envelope_rows(searches), fell_below, strict=True):
            rows.append({"direction": name, "phase": phase, "push_start": start, **r,
                         "fell_below": " ".join(f"{j:g}" for j in below)})
    with open(out / "walking_envelope.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    res = args.high / 2 ** args.iterations
    print(f"walking push recovery ({BASE.relative_to(ROOT)}), 0.05 s pushes, still up {args.settle:g} s later, "
          f"resolution {res:.2f} N s")
    print(f"{'direction':>10} {'phase':>6} {'start':>7} {'recovered':>10} {'fell':>6} {'fell below':>11}  reference")
    for r in rows:
        phase = "DS" if r["phase"] == "ds" else f"{float(r['phase']):.0%}"
        fell = "-" if math.isnan(r["fell"]) else f"{r['fell']:.1f}"
        print(f"{r['direction']:>10} {phase:>6} {r['push_start']:>6.3f}s {r['recovered']:>8.1f}Ns {fell:>6} "
              f"{r['fell_below'] or '-':>11}  {REFERENCE[r['direction']]}")
    print(f"wrote {out / 'walking_envelope.csv'}")


if __name__ == "__main__":
    main()
