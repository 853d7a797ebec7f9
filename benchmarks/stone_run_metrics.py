"""The stepping-stone figures of one `m2v2 simulate` run (the benchmark's, from its logs):
crossed, stones reached of the course, touchdowns and each one's overhang.

    python benchmarks/stone_run_metrics.py OUT_DIR [OUT_DIR ...]

OUT_DIR holds the run's scenario.yaml and logs.npz. A run stood if its logs reach the
scenario's duration with the estimate valid (as `m2v2 simulate` reports it).
"""

import argparse
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> None:
    from m2v2.analysis.signal_logs import SignalLogs
    from m2v2.analysis.stepping_stones import stepping_stone_metrics
    from m2v2.control.support_geometry import controller_plant
    from m2v2.experiments.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", nargs="+")
    args = parser.parse_args(argv)
    for out in map(pathlib.Path, args.out):
        scenario = load_scenario(out / "scenario.yaml")
        logs = SignalLogs.load(out / "logs.npz")
        end = float(logs.t("plant_state")[-1])
        stood = end >= scenario.duration - 2 * scenario.log_period
        m = stepping_stone_metrics(logs, controller_plant(), scenario.terrain, stood)
        course = len(scenario.terrain.all_stones()) - 2
        over = " ".join(f"{100 * d.overhang:.1f}" for d in m.touchdowns)
        print(f"{out}: {'crossed' if m.crossed else 'not crossed'}, "
              f"{'stood to' if stood else 'fell at'} {end:.2f} s, stones {m.stones_reached}/{course}, "
              f"{len(m.touchdowns)} touchdowns, max overhang {100 * m.overhang_max:.1f} %\n  overhangs [%]: {over}")


if __name__ == "__main__":
    main()
