"""Command line: `m2v2 simulate SCENARIO.yaml [--set YAML]... [--out DIR] [--meshcat-html]`,
`m2v2 diagram SCENARIO.yaml [--set YAML]... [--out FILE.svg]`,
`m2v2 plot LOGS.npz [--signals a,b,...] [--out DIR]` (re-plot a saved run),
`m2v2 interactive SCENARIO.yaml [--set YAML]... [--duration S]` (push it yourself, in Meshcat),
`m2v2 sweep SPEC.yaml [--workers N | --dask ADDRESS] [--out DIR] [--table results.csv]`.

Exit status: 0 the robot stayed up (recovered from every push), 3 it fell, 4 the simulation
diverged, 5 the estimator failed, 1 bad input (scenario, model or output folder), 2 a usage
error on the command line. `m2v2 sweep` returns 0 when every case ran (falls are results),
1 for a bad spec, and 6 when some case raised (an `error` row; its traceback is kept) or ran
past its `--timeout` (a `timed_out` row, logs kept); `--retry-errors` runs those again.
"""

import argparse
import pathlib
import shutil
import subprocess
import sys

from m2v2.experiments.scenario import ScenarioError, load_scenario
from m2v2.model import ModelError

EXIT_BAD_INPUT = 1
EXIT_SWEEP_ERRORS = 6


def _load(args):
    overrides = list(args.set or [])
    if getattr(args, "duration", None) is not None:
        overrides.append(f"duration: {args.duration!r}")
    return load_scenario(args.scenario, data=overrides)


def _simulate(args) -> int:
    from m2v2.experiments.runner import prepare_out_dir, run_scenario, safe_name
    scenario = _load(args)
    out = prepare_out_dir(args.out if args.out else pathlib.Path("out") / safe_name(scenario.name))
    plant = "continuous" if scenario.robot.plant.time_step == 0 else "discrete"
    print(f"simulating '{scenario.name}' for {scenario.duration:g} s ({plant} plant) ...", flush=True)
    result = run_scenario(scenario, out_dir=out, meshcat_html=args.meshcat_html)
    print(result.summary())
    return result.outcome.exit_code


def _diagram(args) -> int:
    from m2v2.experiments.runner import build_scenario_diagram, prepare_out_dir, safe_name
    scenario = _load(args)
    out = (pathlib.Path(args.out) if args.out
           else pathlib.Path("out") / f"{safe_name(scenario.name)}_diagram.svg")
    prepare_out_dir(out.parent)
    built = build_scenario_diagram(scenario)
    dot = built.diagram.GetGraphvizString(max_depth=2)
    dot_path = out.with_suffix(".dot")
    dot_path.write_text(dot)
    if shutil.which("dot"):
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(out)], check=True)
        print(f"wrote {out} (and {dot_path})")
    else:
        print(f"wrote {dot_path}; Graphviz's 'dot' is not installed, so no SVG "
              f"(install it, e.g. 'apt-get install graphviz' or 'conda install graphviz', "
              f"and run this again)")
    return 0


def _plot(args) -> int:
    from m2v2.analysis.plotting import plot_scenario, plot_signals
    from m2v2.analysis.signal_logs import SignalLogs
    from m2v2.experiments.runner import prepare_out_dir
    logs_path = pathlib.Path(args.logs)
    try:
        logs = SignalLogs.load(logs_path)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    name = logs_path.parent.name
    saved = logs_path.parent / "scenario.yaml"
    if saved.is_file():   # the scenario the run stored beside its logs names it
        try:
            name = load_scenario(saved).name
        except ScenarioError:
            pass
    out = prepare_out_dir(args.out if args.out else logs_path.parent)
    if args.signals:
        names = [n.strip() for n in args.signals.split(",") if n.strip()]
        missing = [n for n in names if n not in logs.data]
        if missing:
            raise ScenarioError(f"{logs_path}: no signal {', '.join(repr(n) for n in missing)}; "
                                f"logged: {', '.join(sorted(logs.data))}")
        files = [plot_signals(logs, names, out / "signals.png", name)]
    else:
        files = plot_scenario(logs, name, out)
    for f in files:
        print(f"wrote {f}")
    return 0


def _interactive(args) -> int:
    from m2v2.experiments.interactive import run_interactive
    scenario = _load(args)
    print(f"'{scenario.name}' paced at real time (Ctrl-C or the Stop button ends it) ...", flush=True)
    try:
        run_interactive(scenario, duration=args.duration)
    except KeyboardInterrupt:
        print("interrupted")
    return 0


def _sweep(args) -> int:
    from m2v2.experiments.sweep import RETRIED, SpecError, run_sweep
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: expected a positive number of processes, got {args.workers}")
    try:
        result = run_sweep(args.spec, out_dir=args.out, workers=args.workers, dask=args.dask,
                           table=args.table, progress=not args.no_progress, retry_errors=args.retry_errors,
                           timeout=args.timeout)
    except SpecError as e:
        raise ScenarioError(str(e)) from None
    print(result.summary())
    for pair in args.map or ():
        from m2v2.experiments.envelope import plot_success_map
        x, _, y = pair.partition(",")
        missing = [c for c in (x, y) if c not in result.table]
        if missing:
            raise ScenarioError(f"--map {pair}: no column {missing[0]!r} in the table; inputs: "
                                f"{', '.join(c for c in result.table.columns if '.' in c or c.startswith('push_'))}")
        try:
            print(f"wrote {plot_success_map(result.table, x, y, result.out_dir / f'success_{x}_{y}.png')}")
        except ValueError as e:
            raise ScenarioError(f"--map {pair}: {e}") from None
    return EXIT_SWEEP_ERRORS if result.table["outcome"].isin(RETRIED).any() else 0


def main(argv=None) -> int:
    """Entry point; returns the process exit code (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="m2v2", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    overrides = dict(action="append", metavar="YAML",
                     help="YAML text applied on top of the scenario file (repeatable), e.g. "
                          "--set 'duration: 2' --set 'pushes: [{start: 1, impulse: 10}]'")
    sim = sub.add_parser("simulate", help="run a scenario, print what happened, write logs and plots")
    sim.add_argument("scenario", help="scenario YAML file, e.g. diagrams/stand.yaml")
    sim.add_argument("--set", **overrides)
    sim.add_argument("--out", help="output folder (default: out/<scenario name>)")
    sim.add_argument("--meshcat-html", action="store_true", help="also save a Meshcat replay as HTML")
    sim.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    sim.set_defaults(run=_simulate)
    dia = sub.add_parser("diagram", help="write the scenario's Diagram as Graphviz (SVG if 'dot' exists)")
    dia.add_argument("scenario")
    dia.add_argument("--set", **overrides)
    dia.add_argument("--out", help="output .svg path (default: out/<name>_diagram.svg)")
    dia.set_defaults(run=_diagram)
    live = sub.add_parser("interactive", help="run a scenario at real time in Meshcat with a push button "
                                              "(and walking sliders) and the overlays drawn live")
    live.add_argument("scenario")
    live.add_argument("--set", **overrides)
    live.add_argument("--duration", type=float, help="stop after this much simulated time [s] "
                                                     "(default: run until the Stop button)")
    live.set_defaults(run=_interactive)
    plot = sub.add_parser("plot", help="re-plot a saved run's logs.npz without simulating")
    plot.add_argument("logs", help="a run's logs.npz, e.g. out/balance_push/logs.npz")
    plot.add_argument("--signals", help="comma-separated signal names to plot against time "
                                        "(default: the standard figures)")
    plot.add_argument("--out", help="output folder (default: beside the logs)")
    plot.set_defaults(run=_plot)
    sweep = sub.add_parser("sweep", help="run a sweep spec (grid or random overrides of a scenario) in parallel "
                                         "into one table")
    sweep.add_argument("spec", help="sweep spec YAML, e.g. sweeps/balance_grid.yaml")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    where.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask cluster, e.g. tcp://host:8786")
    sweep.add_argument("--out", help="output folder (default: out/sweeps/<spec name>); a rerun skips "
                                     "the cases already finished there")
    sweep.add_argument("--table", default="results.csv", help="table file name in the output folder, "
                                                               ".csv or .parquet (default: results.csv)")
    sweep.add_argument("--map", action="append", metavar="X,Y",
                       help="also plot the success rate over two table columns (repeatable), e.g. "
                            "--map push_direction_deg,push_impulse or --map push.phase,push.impulse")
    sweep.add_argument("--retry-errors", action="store_true", help="run again the cases that raised or timed out")
    sweep.add_argument("--timeout", type=float, metavar="SECONDS",
                       help="each case's wall-clock budget (overrides the spec's timeout); a case past it "
                            "is stopped and recorded as timed_out with its logs")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(run=_sweep)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, ModelError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
