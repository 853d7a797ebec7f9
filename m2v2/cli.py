"""Command line: `m2v2 simulate SCENARIO.yaml [--out DIR] [--meshcat-html]`,
`m2v2 diagram SCENARIO.yaml [--out FILE]`."""

import argparse
import pathlib
import shutil
import subprocess
import sys

from m2v2.model import ModelError
from m2v2.scenario import ScenarioError, load_scenario


def _simulate(args) -> int:
    from m2v2.simulation import run_scenario
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario.duration = args.duration
    out = pathlib.Path(args.out) if args.out else pathlib.Path("out") / scenario.name
    print(f"simulating '{scenario.name}' for {scenario.duration:g} s "
          f"({'continuous' if scenario.plant.time_step == 0 else 'discrete'} plant) ...", flush=True)
    result = run_scenario(scenario, out_dir=out, meshcat_html=args.meshcat_html)
    print(result.summary())
    return 2 if result.diverged else 0


def _diagram(args) -> int:
    from m2v2.simulation import build_scenario_diagram
    scenario = load_scenario(args.scenario)
    built = build_scenario_diagram(scenario)
    out = pathlib.Path(args.out) if args.out else pathlib.Path("out") / f"{scenario.name}_diagram.svg"
    out.parent.mkdir(parents=True, exist_ok=True)
    dot = built.diagram.GetGraphvizString(max_depth=1)
    dot_path = out.with_suffix(".dot")
    dot_path.write_text(dot)
    if shutil.which("dot"):
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(out)], check=True)
        print(f"wrote {out} (and {dot_path})")
    else:
        print(f"wrote {dot_path}; install Graphviz ('dot') to render it as SVG")
    return 0


def main(argv=None) -> int:
    """Entry point; returns the process exit code (0 ok, 1 bad input, 2 diverged)."""
    parser = argparse.ArgumentParser(prog="m2v2", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run a scenario, print what happened, write logs and plots")
    sim.add_argument("scenario", help="scenario YAML file, e.g. diagrams/stand.yaml")
    sim.add_argument("--out", help="output folder (default: out/<scenario name>)")
    sim.add_argument("--meshcat-html", action="store_true", help="also save a Meshcat replay as HTML")
    sim.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    sim.set_defaults(run=_simulate)
    dia = sub.add_parser("diagram", help="write the scenario's Diagram as Graphviz (SVG if 'dot' exists)")
    dia.add_argument("scenario")
    dia.add_argument("--out", help="output .svg path (default: out/<name>_diagram.svg)")
    dia.set_defaults(run=_diagram)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, ModelError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
