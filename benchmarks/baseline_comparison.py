"""The capturability-based walking controller against the ZMP-preview baseline (Kajita et al.
2003; Tedrake et al. 2015), on the same robot, sensors, estimator switch and pushes.

For each controller (`diagrams/walk.yaml`, `!WalkingController`; `diagrams/walk_zmp.yaml`,
`!ZmpPreviewController`):
  1. flat walking for --walk-time s: steps, average speed, touchdown error, CoP tracking (the
     force plate's CoP against the stance controller's desired CoP, RMS while walking), CPU
     time per simulated second;
  2. the walking push envelope: the largest impulse of a --pulse s push at the hips, at 45 %
     of a left swing (the first after --push-after s, timed on the controller's own flat walk:
     the capturability controller's swings are not on a clock), that leaves it walking 2 s
     later, bisected for pushes outward (+y, to the swing leg's side: the paper's push),
     inward (-y, toward the stance leg), forward and backward;
  3. optionally (--paper-pushes) the paper's three 15 N s pushes to the left (Sec. 5.2).
One table (markdown, for BUILD_NOTES.md) and a figure, the envelopes side by side.

    python benchmarks/baseline_comparison.py [--estimator] [--iterations 3] [--high 24]
        [--directions outward,inward,forward,backward] [--workers 1] [--out DIR]

By default both controllers get the ground-truth state (--estimator: the estimator in the
loop). Bisection runs are sweep cases (m2v2.experiments.sweep): a rerun into the same --out
replays finished runs. Runs from any working directory.
"""

import argparse
import math
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

import numpy as np  # noqa: E402

CONTROLLERS = {"capturability": ROOT / "diagrams" / "walk.yaml", "zmp_preview": ROOT / "diagrams" / "walk_zmp.yaml"}
#: Each controller's own overrides, so that both walk the same gait: walk.yaml takes the
#: paper's 0.35 m steps, the baseline's plan 0.30 m steps every 0.9 s.
GAIT = {"capturability": ["controller: !WalkingController {footstep: {step_time_gain: 0.85}}"], "zmp_preview": []}
TRUE_STATE = "estimator: {use_ground_truth_state: true}"
#: Push directions [deg] (0 forward, 90 to the left) for a push during a left swing.
DIRECTIONS = {"outward": 90.0, "inward": -90.0, "forward": 0.0, "backward": 180.0}
#: The controller states of a left swing (right stance): mid and terminal.
LEFT_SWING = (7, 8)


def left_swings(logs) -> list[tuple[float, float]]:
    """(start, end) [s] of every left swing (mid and terminal swing) of a run."""
    t = logs.t("controller_state")
    swinging = np.isin(np.rint(logs["controller_state"][:, 0]), LEFT_SWING).astype(int)
    edges = np.flatnonzero(np.diff(swinging))
    starts = [t[k + 1] for k in edges if swinging[k + 1]]
    ends = [t[k + 1] for k in edges if not swinging[k + 1]]
    return [(a, min((e for e in ends if e > a), default=math.nan)) for a in starts]


def cop_tracking_rms(logs, t0: float, t1: float) -> float:
    """RMS [m] of the force plate's CoP minus the desired CoP over [t0, t1]."""
    t = logs.t("desired_cop")
    w = (t >= t0) & (t <= t1)
    err = np.linalg.norm(logs["measured_cop"][w] - logs["desired_cop"][w], axis=1)
    return float(np.sqrt(np.mean(err ** 2)))


def flat_walk(name: str, scenario_file: pathlib.Path, overrides: list[str], walk_time: float) -> dict:
    from m2v2.analysis.metrics import walking_metrics
    from m2v2.capturability.capture_region import omega0_of
    from m2v2.control.support_geometry import controller_plant
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    from m2v2.model import nominal_com_height

    scenario = load_scenario(scenario_file, data=[*overrides, f"duration: {walk_time}"])
    cpu = time.process_time()
    result = run_scenario(scenario)
    cpu = time.process_time() - cpu
    plant = controller_plant(scenario.robot.model)
    omega0 = omega0_of(nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), scenario.initial.posture))
    m = walking_metrics(result.logs, plant, omega0)
    t = result.logs.t("controller_state")
    moving = t[np.rint(result.logs["controller_state"][:, 0]) != 0]
    t0 = float(moving[0]) if len(moving) else 0.0
    t1 = m.touchdowns[-1].time if m.touchdowns else float(t[-1])
    end = result.end_time if result.end_time is not None else math.nan
    row = {"controller": name, "stood": result.stood, "fell_at": end, "steps": m.steps,
           "speed": m.average_speed, "touchdown_error_max": m.touchdown_error_max,
           "cop_rms": cop_tracking_rms(result.logs, t0, t1), "lateral": m.lateral_drift,
           "cpu_per_sim_s": cpu / max(float(t[-1]), 1e-9), "swings": left_swings(result.logs)}
    print(f"{name}: {result.summary()}", flush=True)
    return row


def push_time(swings: list[tuple[float, float]], after: float, fraction: float) -> float:
    """When to push: `fraction` into the first complete left swing that begins after `after`."""
    for a, b in swings:
        if a >= after and math.isfinite(b):
            return a + fraction * (b - a)
    raise SystemExit(f"no complete left swing after {after} s in the flat walk: lengthen --walk-time")


def paper_pushes(name: str, scenario_file: pathlib.Path, overrides: list[str], swings, fraction: float) -> dict:
    """The paper's walking pushes (Sec. 5.2): 300 N for 0.05 s to the left at the hips, in the
    left swings nearest 4, 8.5 and 13 s, `fraction` into each; still up 3 s after the last."""
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    complete = [(a, b) for a, b in swings if math.isfinite(b)]
    times = [a + fraction * (b - a) for a, b in (min(complete, key=lambda s: abs(s[0] - t)) for t in (4.0, 8.5, 13.0))]
    pushes = ", ".join(f"{{start: {t:.3f}, duration: 0.05, force: [0, 300, 0]}}" for t in times)
    result = run_scenario(load_scenario(scenario_file, data=[*overrides, f"pushes: [{pushes}]",
                                                             f"duration: {times[-1] + 3.0:.3f}"]))
    print(f"{name}, the paper's pushes at {', '.join(f'{t:.2f}' for t in times)} s: {result.summary()}", flush=True)
    return {"times": times, "stood": result.stood, "end": result.end_time, "steps": result.steps_taken}


def plot_side_by_side(envelopes: dict, path: pathlib.Path, title: str, high: float) -> pathlib.Path:
    """Polar envelopes of every controller, and the same as bars per direction; a search that
    recovered even `high` is drawn at `high` with an upward marker."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(12, 5.5))
    ax_p = fig.add_subplot(1, 2, 1, projection="polar")
    ax_b = fig.add_subplot(1, 2, 2)
    labels = list(next(iter(envelopes.values())))
    width = 0.8 / len(envelopes)
    for i, (name, env) in enumerate(envelopes.items()):
        a = np.radians([DIRECTIONS[d] for d in labels])
        j = np.array([env[d]["recovered"] for d in labels], dtype=float)
        unbounded = np.isinf(j)
        j = np.where(unbounded, high, j)
        order = np.argsort(a)
        line, = ax_p.plot(np.r_[a[order], a[order][:1]], np.r_[j[order], j[order][:1]], "o-", label=name)
        if unbounded.any():
            ax_p.plot(a[unbounded], j[unbounded], "^", color=line.get_color(), ms=10)
        x = np.arange(len(labels)) + (i - 0.5 * (len(envelopes) - 1)) * width
        hi = np.array([env[d]["fell"] for d in labels], dtype=float)
        hi = np.where(np.isnan(hi), j, hi)
        ax_b.bar(x, j, width, label=f"{name}: largest recovered (^: even {high:g} N s)")
        ax_b.errorbar(x, 0.5 * (j + hi), yerr=0.5 * (hi - j), fmt="none", ecolor="k", capsize=3)
        for xi in x[unbounded]:
            ax_b.plot(xi, high, "^", color="k", ms=8)
    ax_p.set_theta_zero_location("N")   # forward up, the robot's left to the left
    ax_p.set_title("recovered impulse [N s] by direction (0° forward, 90° left)", fontsize=9)
    ax_p.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.2), fontsize=8)
    ax_b.set_xticks(np.arange(len(labels)), [f"{d}\n({DIRECTIONS[d]:+.0f}°)" for d in labels])
    ax_b.set_ylabel("impulse [N s] (bar: recovered; whisker: up to the least that fell)")
    ax_b.legend(fontsize=8)
    ax_b.grid(True, axis="y", alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimator", action="store_true", help="the estimator in the loop (default: true state)")
    parser.add_argument("--walk-time", type=float, default=15.0, help="flat walk length [s]")
    parser.add_argument("--push-after", type=float, default=3.8, help="push in the first left swing after this [s]")
    parser.add_argument("--swing-fraction", type=float, default=0.45)
    parser.add_argument("--pulse", type=float, default=0.05, help="push duration [s] (the paper's 0.05 s)")
    parser.add_argument("--directions", default=",".join(DIRECTIONS))
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--iterations", type=int, default=3, help="bisection steps (resolution high / 2^n)")
    parser.add_argument("--high", type=float, default=24.0, help="upper end of the search [N s]")
    parser.add_argument("--workers", type=int, default=1, help="local processes for the bisection")
    parser.add_argument("--no-envelope", action="store_true", help="flat walking only")
    parser.add_argument("--paper-pushes", action="store_true", help="also the paper's three 15 N s pushes")
    parser.add_argument("--out", default=str(ROOT / "out" / "baseline_comparison"))
    parser.add_argument("--figure", default=None, help="figure path (default: OUT/envelopes.png)")
    args = parser.parse_args(argv)

    from m2v2.experiments.envelope import bisect_envelopes

    out = pathlib.Path(args.out)
    base_overrides = [] if args.estimator else [TRUE_STATE]
    state = "estimator in the loop" if args.estimator else "ground-truth state"
    names = args.controllers.split(",")
    directions = args.directions.split(",")
    walks, envelopes, pushes, paper = {}, {}, {}, {}
    for name in names:
        walks[name] = flat_walk(name, CONTROLLERS[name], [*base_overrides, *GAIT[name]], args.walk_time)
    if args.paper_pushes:
        for name in names:
            paper[name] = paper_pushes(name, CONTROLLERS[name], [*base_overrides, *GAIT[name]], walks[name]["swings"],
                                       args.swing_fraction)
    if not args.no_envelope:
        for name in names:
            start = push_time(walks[name]["swings"], args.push_after, args.swing_fraction)
            pushes[name] = start
            overrides = [*base_overrides, *GAIT[name],
                         f"pushes: [{{start: {start:.3f}, duration: {args.pulse}, impulse: 1.0}}]"]
            print(f"{name}: envelope, push at {start:.3f} s ({args.swing_fraction:.0%} of a left swing)", flush=True)
            searches = bisect_envelopes(CONTROLLERS[name], [DIRECTIONS[d] for d in directions], [args.pulse],
                                        out / name, high=args.high, iterations=args.iterations,
                                        overrides=overrides, workers=args.workers)
            envelopes[name] = {d: {"recovered": math.inf if s.unbounded else s.lo,
                                   "fell": s.hi if s.hi is not None else math.nan}
                               for d, s in zip(directions, searches, strict=True)}

    res = args.high / 2 ** args.iterations
    print(f"\nbaseline comparison, {state}, {time.strftime('%Y-%m-%d')}")
    head = ["controller", "flat walk", "steps", "speed [m/s]", "touchdown err max [cm]", "CoP tracking RMS [cm]",
            "CPU s / sim s"]
    if paper:
        head += ["paper's 3 x 15 N s"]
    if envelopes:
        head += [f"{d} ({DIRECTIONS[d]:+.0f}°) [N s]" for d in directions] + ["push at [s]"]
    print("| " + " | ".join(head) + " |")
    print("|" + " --- |" * len(head))
    for name in names:
        w = walks[name]
        cells = [name, "stood" if w["stood"] else f"fell at {w['fell_at']:.2f} s", str(w["steps"]),
                 f"{w['speed']:.3f}", f"{w['touchdown_error_max'] * 100:.1f}", f"{w['cop_rms'] * 100:.2f}",
                 f"{w['cpu_per_sim_s']:.2f}"]
        if paper:
            p = paper[name]
            cells.append(f"recovered all ({p['steps']} steps)" if p["stood"] else f"fell at {p['end']:.2f} s")
        if envelopes:
            for d in directions:
                e = envelopes[name][d]
                cells.append(f">= {args.high:.0f} (none fell)" if math.isinf(e["recovered"])
                             else f"{e['recovered']:.1f} (fell {e['fell']:.1f})")
            cells.append(f"{pushes[name]:.3f}")
        print("| " + " | ".join(cells) + " |")
    if envelopes:
        print(f"(bisection resolution {res:.1f} N s, pulse {args.pulse} s, {args.swing_fraction:.0%} into a "
              f"left swing, still walking 2 s after the push)")
        figure = plot_side_by_side(envelopes, pathlib.Path(args.figure or out / "envelopes.png"),
                                   f"walking push envelope, {state}, pulse {args.pulse} s at "
                                   f"{args.swing_fraction:.0%} of a left swing (resolution {res:.1f} N s)", args.high)
        print(f"wrote {figure}")


if __name__ == "__main__":
    main()
