"""Monte Carlo push recovery (issue: sweeps and robustness, item 4).

Runs the spec sweeps/monte_carlo_<task>.yaml, or --spec (random pushes with impulses up to
90 % of the measured envelope, sensor noise, per-link mass and inertia errors up to +-10 %,
friction 0.6-1.0), then reports the recovered fraction with its 95 % (Wilson) interval, lists
every failure with its seeds and logs, how many fell before their push (the unpushed robot's
own falls, not the push's), and says what the failures have in common: for each input, where
the failures sit in the input's range against the recoveries. Writes results.csv,
failures.csv and the success-rate maps to --out.

    python benchmarks/monte_carlo.py [--task balance|walk] [--spec sweeps/monte_carlo_balance_all_round.yaml]
        [--cases 200] [--workers 2 | --dask ADDRESS]
        [--envelope out/envelope_balance/envelope.csv] [--timeout SECONDS]

--task walk runs sweeps/monte_carlo_walk.yaml: random pushes in a left swing of walk.yaml
(push.phase of that swing), its envelope by direction and swing phase.
"""

import argparse
import csv
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success fraction k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def read_envelope(path: pathlib.Path, duration: float = 0.1) -> dict:
    """{direction_deg: [...], impulse: [...]} from push_recovery.py's envelope.csv, its rows of
    pulse length `duration` [s]."""
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if math.isclose(float(r["duration"]), duration)]
    if not rows:
        raise SystemExit(f"error: {path}: no envelope rows for a {duration:g} s pulse")
    return {"direction_deg": [float(r["direction_deg"]) for r in rows],
            "impulse": [float(r["recovered"]) for r in rows]}


def common_features(table, inputs: list[str]) -> list[str]:
    """Per input: the failures' median and range against the recoveries' (the quantile of
    the failures' median among the recoveries says where in the range failures gather)."""
    import numpy as np

    from m2v2.experiments.sweep import RETRIED
    ok = table["recovered"].astype(bool)
    lines = []
    for name in inputs:
        x = table[name].astype(float)
        bad, good = x[~ok & ~table["outcome"].isin(RETRIED)], x[ok]
        if len(bad) == 0 or len(good) == 0:
            continue
        q = float(np.mean(good.to_numpy() < np.median(bad)))
        lines.append(f"  {name:<28} failures median {np.median(bad):9.3f} (range {bad.min():.3f}..{bad.max():.3f}); "
                     f"recoveries median {np.median(good):9.3f}; failures' median at the {q:.0%} quantile "
                     f"of the recoveries")
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=("balance", "walk"), default="balance")
    parser.add_argument("--spec", type=pathlib.Path, default=None,
                        help="the Monte Carlo spec (default: sweeps/monte_carlo_<task>.yaml)")
    parser.add_argument("--cases", type=int, default=None, help="number of random cases (default: the spec's)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    where.add_argument("--dask", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--envelope", type=pathlib.Path, help="balancing: envelope.csv from push_recovery.py "
                                                               "(default: the spec's measured envelope)")
    parser.add_argument("--out", default=None, help="output folder (default: out/<the spec's file name>)")
    parser.add_argument("--timeout", type=float, default=None,
                        help="each case's wall-clock budget [s]; a case past it is a timed_out row")
    args = parser.parse_args(argv)

    import yaml

    from m2v2.experiments.envelope import plot_success_map
    from m2v2.experiments.sweep import run_sweep, spec_from_dict
    spec_path = args.spec.resolve() if args.spec is not None else ROOT / "sweeps" / f"monte_carlo_{args.task}.yaml"
    if not spec_path.is_file():
        raise SystemExit(f"error: {spec_path}: no such Monte Carlo spec")
    data = yaml.safe_load(spec_path.read_text())
    if args.envelope is not None and "phase" in (data.get("envelope") or {}):
        # push_recovery.py's envelope.csv has no phase axis: it cannot replace a phased one.
        raise SystemExit(f"error: --envelope: {spec_path.name}'s envelope depends on the swing phase; "
                         f"edit the spec's envelope instead")
    if args.cases is not None:
        data["random"]["cases"] = args.cases   # case i is the same draw whatever the count
    if args.envelope is not None:
        data["envelope"] = read_envelope(args.envelope)
        lo, hi = min(data["envelope"]["direction_deg"]), max(data["envelope"]["direction_deg"])
        # Directions only where the envelope was measured (the whole circle if it was).
        data["random"]["draws"]["push.direction_deg"] = {"uniform": [lo, hi] if hi - lo < 300 else [-180.0, 180.0]}
    spec = spec_from_dict(data, spec_path.parent, str(spec_path))
    out = pathlib.Path(args.out or ROOT / "out" / spec_path.stem)
    result = run_sweep(spec, out_dir=out, workers=args.workers, dask=args.dask, timeout=args.timeout)
    t = result.table
    if "push_impulse" not in t or t["push_impulse"].isna().any():
        # Rows from before the sweep recorded the applied push: read it from each row's scenario.
        from m2v2.experiments.scenario import load_scenario
        from m2v2.experiments.sweep import push_columns
        applied = [push_columns(load_scenario(data=s)) for s in t["scenario"]]
        for name in applied[0]:
            t[name] = [a[name] for a in applied]
    print(result.summary())
    n, k = len(t), int(t["recovered"].sum())
    lo, hi = wilson_interval(k, n)
    print(f"\nrecovered {k} of {n} = {k / n:.1%} (95 % interval {lo:.1%}..{hi:.1%}); goal >= 95 %")
    failures = t[~t["recovered"].astype(bool)]
    cols = ["case", "outcome", "fall_time", "push_direction_deg", "push_impulse", "push.envelope_fraction",
            "push.start", "robot.ground.friction", "seed", "robot.model_error.seed", "steps", "margin_min", "logs",
            "error"]
    failures[[c for c in cols if c in failures]].to_csv(out / "failures.csv", index=False)
    print(f"failures ({len(failures)}), with their seeds, in {out / 'failures.csv'}")
    before = failures[failures["fall_time"].astype(float) < failures["push_start"].astype(float)]
    # A fall before the push is the unpushed robot's (its noise seed, its model error), not
    # the push's: counted apart, so that a fix of the gait itself shows up here.
    print(f"  of which fell before the push: {len(before)}"
          + (f" (cases {', '.join(str(c) for c in before['case'])})" if len(before) else ""))
    inputs = ["push_direction_deg", "push_impulse", "push.envelope_fraction", "push_start", "push.phase",
              "robot.ground.friction"]
    print("what the failures have in common:")
    print("\n".join(common_features(t, [c for c in inputs if c in t])) or "  (no failures)")
    maps = [plot_success_map(t, "push_direction_deg", "push_impulse", out / "success_direction_impulse.png",
                             x_bins=6, y_bins=6),
            plot_success_map(t, "push.phase" if "push.phase" in t else "push_start", "push_impulse",
                             out / ("success_phase_impulse.png" if "push.phase" in t else "success_start_impulse.png"),
                             x_bins=6, y_bins=6)]
    print("wrote " + ", ".join(str(m) for m in maps))


if __name__ == "__main__":
    main()
