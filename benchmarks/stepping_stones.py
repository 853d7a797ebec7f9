"""Stepping stones over random courses (Sec. 5.2, Fig. 21): fraction crossed, touchdown
overhang, and a lateral push while on the stones.

For each seed, `diagrams/stepping_stones.yaml`'s course generator draws a new course (groups
of three, gaps, widths, lateral offsets and yaws within the ranges given here); the robot
walks it start to stop with the SEA model, sensor noise and the estimator in the loop. On
ground truth it reports: crossed (standing, both feet on the end pad at the end), the stones
reached, and each touchdown's overhang (the fraction of the sole's area off its stone 0.05 s
after the controller saw it land). The push runs (--push-seeds) repeat the first seeds'
courses with a lateral push of --push-impulse N s (0.05 s long, to the left) at --push-phase
of a swing on the stones: outward, in the first left swing that starts after --push-time s,
and inward (toward the stance foot), in the first right swing after it. The swings are read
off the same course's unpushed run (the run is deterministic up to the push), so the push
comes at the same phase of the gait whatever its timing. Recovered = crossed all the same.

    python benchmarks/stepping_stones.py [--seeds 20] [--groups 7] [--workers 2]
        [--gap-max 0.06] [--group-gap-max 0.08] [--offset-max 0.05] [--push-seeds 5]
        [--push-impulse 10] [--push-time 7.0] [--push-phase 0.45] [--set YAML]...
        [--out out/stepping_stones_bench]

Writes results.csv (one row per run) to --out and prints the summary; a rerun into the same
--out with the same ranges, push time and phase and overrides runs only what is not in it yet
(runs whose process died are listed as not run, and the exit status is 1). Runs from any
working directory.
"""

import argparse
import csv
import json
import math
import pathlib
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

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
        overrides.append(f"pushes: [{{start: {case['push_start']!r}, duration: 0.05, impulse: {case['push']}, "
                         "direction: [0, 1, 0]}]")
    scenario = load_scenario(SCENARIO, data=overrides)
    cpu = time.process_time()
    result = run_scenario(scenario, out_dir=None, plots=False)
    m = stepping_stone_metrics(result.logs, controller_plant(), scenario.terrain, result.stood)
    course = len(scenario.terrain.all_stones()) - 2
    swings = {} if case["push"] else swing_windows(result.logs, case["push_time"])
    return {"seed": case["seed"], "push": case["push"], "side": case.get("side", ""),
            "push_start": f"{case['push_start']:.3f}" if case["push"] else "",
            "left_swing": swings.get("left", ""), "right_swing": swings.get("right", ""),
            "crossed": int(m.crossed), "fell": int(result.fell),
            "fall_time": "" if result.fall_time is None else f"{result.fall_time:.2f}",
            "stones": course, "stones_reached": m.stones_reached, "touchdowns": len(m.touchdowns),
            "overhang_max": f"{m.overhang_max:.4f}",
            "overhangs": " ".join(f"{d.overhang:.3f}" for d in m.touchdowns),
            "cpu_s": f"{time.process_time() - cpu:.0f}"}


#: The pushes: which swing each comes in, for a push to the left.
SIDES = {"outward": "left", "inward": "right"}


def swing_windows(logs, after: float) -> dict[str, str]:
    """{'left': 'start-end', 'right': ...} [s]: each leg's first mid swing that starts after
    `after` s in a run's logs (metrics.first_state_window); a leg with none is left out."""
    from m2v2.analysis.metrics import first_state_window
    from m2v2.control.gait import ControllerState
    found = {}
    for leg, state in (("left", ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING),
                       ("right", ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING)):
        window = first_state_window(logs, state, after)
        if window is not None:
            found[leg] = f"{window[0]:.3f}-{window[1]:.3f}"
    return found


def push_start(window: str, phase: float) -> float | None:
    """When the push starts [s]: `phase` of the swing 'start-end' [s] (None: no such swing)."""
    if not window:
        return None
    start, end = (float(v) for v in window.split("-"))
    return start + phase * (end - start)


def finished_rows(path: pathlib.Path) -> list[dict]:
    """The rows of an earlier run's results.csv (none if there is no such file), with seed,
    push and crossed as numbers, as _run returns them."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"], r["push"], r["crossed"] = int(r["seed"]), float(r["push"]), int(r["crossed"])
        r.setdefault("side", "")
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
    parser.add_argument("--push-time", type=float, default=7.0,
                        help="[s], on the stones: the pushes come in the first swings after it")
    parser.add_argument("--push-phase", type=float, default=0.45, help="fraction of the swing")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="YAML",
                        help="scenario override on top of the course (repeatable)")
    parser.add_argument("--out", default=str(ROOT / "out" / "stepping_stones_bench"))
    args = parser.parse_args(argv)
    gen = {"groups": args.groups, "gap_max": args.gap_max, "group_gap_max": args.group_gap_max,
           "offset_max": args.offset_max}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    plain_cases = [{"seed": s, "push": 0.0, "push_time": args.push_time, "generator": gen, "set": args.set}
                   for s in seeds]
    push_seeds = set(list(seeds)[:args.push_seeds])
    n_cases = len(plain_cases) + len(SIDES) * len(push_seeds)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Rows are written as they finish, so an interrupted benchmark keeps what it measured, and
    # a rerun into the same --out runs only the cases not in its results.csv: a worker that
    # dies (a segfault inside libdrake killed one twice on 2026-12-21) breaks the pool and
    # every case still pending, which are then reported as not run, not counted.
    settings = {"generator": gen, "push_time": args.push_time, "push_phase": args.push_phase, "set": args.set}
    recorded = out / "settings.json"
    if (out / "results.csv").is_file():
        if not recorded.is_file() or json.loads(recorded.read_text()) != settings:
            raise SystemExit(f"{out}: holds the results of a run with other course ranges, push time or "
                             "phase or overrides (or with none recorded); give another --out")
    recorded.write_text(json.dumps(settings))
    key = lambda c: (c["seed"], c["push"], c.get("side", ""))   # noqa: E731
    wanted = {key(c) for c in plain_cases} | {(s, args.push_impulse, side) for s in push_seeds for side in SIDES}
    rows = [r for r in finished_rows(out / "results.csv") if key(r) in wanted]
    done = {key(r) for r in rows}
    errors = []

    def pushed_after(row: dict) -> list[dict]:
        # The seed's pushed runs, timed off its unpushed run's swings; those not yet run.
        if row["seed"] not in push_seeds:
            return []
        found = []
        for side, leg in SIDES.items():
            case = {"seed": row["seed"], "push": args.push_impulse, "side": side, "push_time": args.push_time,
                    "generator": gen, "set": args.set}
            if key(case) in done:
                continue
            case["push_start"] = push_start(row[f"{leg}_swing"], args.push_phase)
            if case["push_start"] is None:
                errors.append(f"seed={row['seed']} {side}: no {leg} swing after {args.push_time:g} s")
                print(f"seed={row['seed']} {side} ERROR: no {leg} swing after {args.push_time:g} s "
                      "in the unpushed run", flush=True)
                continue
            found.append(case)
        return found

    todo = [c for c in plain_cases if key(c) not in done]
    todo += [c for r in rows if not r["push"] for c in pushed_after(r)]
    if rows:
        print(f"{len(rows)} runs already in {out / 'results.csv'}; running the other "
              f"{n_cases - len(rows)}", flush=True)
    with ProcessPoolExecutor(max_workers=args.workers) as pool, open(out / "results.csv", "a", newline="") as f:
        writer = None
        futures = {pool.submit(_run, case): case for case in todo}
        while futures:
            finished, _ = wait(futures, return_when=FIRST_COMPLETED)
            for future in finished:
                case = futures.pop(future)
                name = f"seed={case['seed']} push={case['push']}" + (f" {case['side']}" if case["push"] else "")
                try:
                    row = future.result()
                except Exception as e:  # noqa: BLE001 -- a dead worker or a crash is this case's error
                    errors.append(f"{name} {type(e).__name__}")
                    print(f"{name} ERROR {type(e).__name__}: {e}", flush=True)
                    if not case["push"] and case["seed"] in push_seeds:
                        errors += [f"seed={case['seed']} {side}: its unpushed run did not finish" for side in SIDES]
                    continue
                rows.append(row)
                done.add(key(row))
                print(" ".join(f"{k}={v}" for k, v in row.items() if k != "overhangs"), flush=True)
                if writer is None:
                    writer = csv.DictWriter(f, fieldnames=list(row))
                    if f.tell() == 0:
                        writer.writeheader()
                writer.writerow(row)
                f.flush()
                if not row["push"]:
                    for c in pushed_after(row):
                        try:
                            futures[pool.submit(_run, c)] = c
                        except Exception as e:  # noqa: BLE001 -- a pool a dead worker broke takes no more
                            errors.append(f"seed={c['seed']} push={c['push']} {c['side']} {type(e).__name__}")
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
    for side, leg in SIDES.items():
        these = [r for r in pushed if r["side"] == side]
        if these:
            print(f"  pushed {side:<8}    {args.push_impulse:g} N s left at {args.push_phase:.0%} of the first {leg} "
                  f"swing after {args.push_time:g} s: recovered and crossed {sum(r['crossed'] for r in these)}"
                  f"/{len(these)}")
    cpu = [float(r["cpu_s"]) for r in rows]
    print(f"  CPU time per run    {min(cpu):.0f}-{max(cpu):.0f} s; wrote {out / 'results.csv'}")
    if errors:
        print(f"  NOT RUN             {len(errors)} of {n_cases} runs did not finish ({', '.join(errors)}); "
              "the figures above leave them out: rerun with the same --out to run them")
    if errors or not math.isfinite(sum(cpu)):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
