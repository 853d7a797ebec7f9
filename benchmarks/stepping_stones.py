"""Stepping stones over random courses (Sec. 5.2, Fig. 21): fraction crossed, touchdown
overhang, and a lateral push while on the stones.

For each seed, `diagrams/stepping_stones.yaml`'s course generator draws a new course (groups
of three, gaps, widths, lateral offsets and yaws within the ranges given here); the robot
walks it start to stop with the SEA model, sensor noise and the estimator in the loop. On
ground truth it reports: crossed (standing, both feet on the end pad at the end), the stones
reached, and each touchdown's overhang (the fraction of the sole's area off its stone 0.05 s
after the controller saw it land). The push runs (--push-seeds) repeat the first seeds' courses
with a lateral push of --push-impulse N s (0.05 s long, to the left) at --push-time s, while on
the stones: recovered = crossed all the same.

    python benchmarks/stepping_stones.py [--seeds 20] [--groups 7] [--workers 2]
        [--gap-max 0.06] [--group-gap-max 0.08] [--offset-max 0.05] [--push-seeds 5]
        [--push-impulse 10] [--push-time 7.0] [--set YAML]... [--out out/stepping_stones_bench]

Writes results.csv (one row per run) to --out and prints the summary; a rerun into the same
--out with the same ranges, push time and overrides runs only what is not in it yet (runs whose
process died are listed as not run, and the exit status is 1). Runs from any working directory.
"""

import argparse
import csv
import json
import math
import pathlib
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

SCENARIO = ROOT / "diagrams" / "stepping_stones.yaml"


def _run(case: dict) -> dict:
    from m2v2.analysis.stepping_stones import stepping_stone_metrics
    from m2v2.control.support_geometry import controller_plant
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario

    g = case["generator"]
    terrain = (f"terrain: !SteppingStones {{floor_depth: 0.5, generator: {{seed: {case['seed']}, "
               f"groups: {g['groups']}, gap: [0.0, {g['gap_max']}], group_gap: [0.03, {g['group_gap_max']}], "
               f"lateral_offset: [{-g['offset_max']}, {g['offset_max']}], end_pad: [3.0, 0.6]}}}}")
    overrides = [terrain, f"seed: {case['seed']}", *case["set"]]
    if case["push"]:
        overrides.append(f"pushes: [{{start: {case['push_time']}, duration: 0.05, impulse: {case['push']}, "
                         "direction: [0, 1, 0]}]")
    scenario = load_scenario(SCENARIO, data=overrides)
    cpu = time.process_time()
    result = run_scenario(scenario, out_dir=None, plots=False)
    m = stepping_stone_metrics(result.logs, controller_plant(), scenario.terrain, result.stood)
    course = len(scenario.terrain.all_stones()) - 2
    return {"seed": case["seed"], "push": case["push"], "crossed": int(m.crossed), "fell": int(result.fell),
            "fall_time": "" if result.fall_time is None else f"{result.fall_time:.2f}",
            "stones": course, "stones_reached": m.stones_reached, "touchdowns": len(m.touchdowns),
            "overhang_max": f"{m.overhang_max:.4f}",
            "overhangs": " ".join(f"{d.overhang:.3f}" for d in m.touchdowns),
            "cpu_s": f"{time.process_time() - cpu:.0f}"}


def finished_rows(path: pathlib.Path) -> list[dict]:
    """The rows of an earlier run's results.csv (none if there is no such file), with seed,
    push and crossed as numbers, as _run returns them."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"], r["push"], r["crossed"] = int(r["seed"]), float(r["push"]), int(r["crossed"])
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--groups", type=int, default=7)
    parser.add_argument("--gap-max", type=float, default=0.06, help="largest gap inside a group [m]")
    parser.add_argument("--group-gap-max", type=float, default=0.08, help="largest gap between groups [m]")
    parser.add_argument("--offset-max", type=float, default=0.05, help="largest lateral offset [m]")
    parser.add_argument("--push-seeds", type=int, default=5, help="how many of the seeds get a pushed run too")
    parser.add_argument("--push-impulse", type=float, default=10.0, help="[N s], to the left")
    parser.add_argument("--push-time", type=float, default=7.0, help="[s], on the stones")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="YAML",
                        help="scenario override on top of the course (repeatable)")
    parser.add_argument("--out", default=str(ROOT / "out" / "stepping_stones_bench"))
    args = parser.parse_args(argv)
    gen = {"groups": args.groups, "gap_max": args.gap_max, "group_gap_max": args.group_gap_max,
           "offset_max": args.offset_max}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    cases = [{"seed": s, "push": 0.0, "push_time": 0.0, "generator": gen, "set": args.set} for s in seeds]
    cases += [{"seed": s, "push": args.push_impulse, "push_time": args.push_time, "generator": gen, "set": args.set}
              for s in list(seeds)[:args.push_seeds]]
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Rows are written as they finish, so an interrupted benchmark keeps what it measured, and
    # a rerun into the same --out runs only the cases not in its results.csv: a worker that
    # dies (a segfault inside libdrake killed one twice on 2026-12-21) breaks the pool and
    # every case still pending, which are then reported as not run, not counted.
    settings = {"generator": gen, "push_time": args.push_time, "set": args.set}
    recorded = out / "settings.json"
    if (out / "results.csv").is_file():
        if not recorded.is_file() or json.loads(recorded.read_text()) != settings:
            raise SystemExit(f"{out}: holds the results of a run with other course ranges, push time or "
                             "overrides (or with none recorded); give another --out")
    recorded.write_text(json.dumps(settings))
    wanted = {(c["seed"], c["push"]) for c in cases}
    rows = [r for r in finished_rows(out / "results.csv") if (r["seed"], r["push"]) in wanted]
    done = {(r["seed"], r["push"]) for r in rows}
    todo = [c for c in cases if (c["seed"], c["push"]) not in done]
    if rows:
        print(f"{len(rows)} runs already in {out / 'results.csv'}; running the other {len(todo)}", flush=True)
    errors = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool, open(out / "results.csv", "a", newline="") as f:
        writer = None
        futures = {pool.submit(_run, case): case for case in todo}
        for future in as_completed(futures):
            case = futures[future]
            try:
                row = future.result()
            except Exception as e:  # noqa: BLE001 -- a dead worker or a crash is this case's error
                errors.append(f"seed={case['seed']} push={case['push']} {type(e).__name__}")
                print(f"seed={case['seed']} push={case['push']} ERROR {type(e).__name__}: {e}", flush=True)
                continue
            rows.append(row)
            print(" ".join(f"{k}={v}" for k, v in row.items() if k != "overhangs"), flush=True)
            if writer is None:
                writer = csv.DictWriter(f, fieldnames=list(row))
                if f.tell() == 0:
                    writer.writeheader()
            writer.writerow(row)
            f.flush()
    if not rows:
        raise SystemExit("no case finished")
    plain = [r for r in rows if not r["push"]]
    pushed = [r for r in rows if r["push"]]
    overhangs = [float(o) for r in plain for o in r["overhangs"].split()]
    print(f"stepping stones: {len(plain)} courses of {args.groups} groups of three (gaps up to {args.gap_max} m, "
          f"between groups {args.group_gap_max} m, lateral offsets up to {args.offset_max} m)")
    print(f"  crossed             {sum(r['crossed'] for r in plain)}/{len(plain)}")
    if overhangs:
        over = sum(o > 0.10 for o in overhangs)
        mean = sum(overhangs) / len(overhangs)
        print(f"  touchdown overhang  max {max(overhangs) * 100:.1f} %, mean {mean * 100:.2f} % "
              f"of the sole over {len(overhangs)} touchdowns; {over} above 10 %")
    if pushed:
        print(f"  pushed {args.push_impulse:g} N s left at {args.push_time:g} s: recovered and crossed "
              f"{sum(r['crossed'] for r in pushed)}/{len(pushed)}")
    cpu = [float(r["cpu_s"]) for r in rows]
    print(f"  CPU time per run    {min(cpu):.0f}-{max(cpu):.0f} s; wrote {out / 'results.csv'}")
    if errors:
        print(f"  NOT RUN             {len(errors)} of {len(cases)} runs did not finish ({', '.join(errors)}); "
              "the figures above leave them out: rerun with the same --out to run them")
    if errors or not math.isfinite(sum(cpu)):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
