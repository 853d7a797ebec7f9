"""The state estimate's horizontal drift in a run's logs: estimate minus truth of the stance
feet's contact reference points (and of the pelvis) at given times; with --heights, instead,
each sole's height, estimated and true (its contact reference point's, which the walking
state machine's touchdown test reads), and the error of the pelvis's estimated roll and pitch.

    python benchmarks/estimate_drift.py OUT_DIR [--times 8 16 20 24] [--heights]

OUT_DIR: a `m2v2 simulate` output folder (logs.npz, with `plant_state` and
`estimated_state`, and `terrain_correction_estimated` on stepping stones). Prints, per time,
the left and right feet's x, y error [cm] (the foot in contact at that time, both if both),
the pelvis's, and the terrain correction made so far.
"""

import argparse
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> None:
    from m2v2.analysis.signal_logs import SignalLogs
    from m2v2.control.support_geometry import controller_plant
    from m2v2.model import FOOT_BODIES, Side, contact_reference_point_in_foot

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out")
    parser.add_argument("--times", type=float, nargs="+", default=[8.0, 16.0, 20.0, 24.0])
    parser.add_argument("--heights", action="store_true", help="sole heights and pelvis tilt instead")
    args = parser.parse_args(argv)
    logs = SignalLogs.load(pathlib.Path(args.out) / "logs.npz")
    plant = controller_plant()
    ctx = plant.CreateDefaultContext()
    feet = [plant.GetBodyByName(FOOT_BODIES[s]) for s in Side]
    point = contact_reference_point_in_foot()
    t_true, t_est = logs.t("plant_state"), logs.t("estimated_state")
    stance = logs["legs_in_stance"] if "legs_in_stance" in logs.data else None
    corr = logs["terrain_correction_estimated"] if "terrain_correction_estimated" in logs.data else None

    def refs(x):
        plant.SetPositionsAndVelocities(ctx, x)
        return [plant.EvalBodyPoseInWorld(ctx, f).multiply(point)[:2] for f in feet]

    if args.heights:
        _heights(logs, plant, ctx, args.times)
        return
    print("t [s]   left dx dy [cm]   right dx dy [cm]   pelvis dx dy [cm]   correction so far [cm]")
    for t in args.times:
        if t > t_true[-1]:
            print(f"{t:5.1f}   (the run ended at {t_true[-1]:.2f} s)")
            continue
        i, j = int(np.searchsorted(t_true, t)), int(np.searchsorted(t_est, t))
        xt, xe = logs["plant_state"][i], logs["estimated_state"][j]
        rt, re = refs(xt), refs(xe)
        cols = []
        for s in Side:
            on = stance is None or stance[min(j, len(stance) - 1), int(s)] > 0.5
            d = (re[s] - rt[s]) * 100
            cols.append(f"{d[0]:+6.2f} {d[1]:+6.2f}" if on else "     (swing)  ")
        dp = (xe[4:6] - xt[4:6]) * 100
        c = "" if corr is None else "{:+6.2f} {:+6.2f}".format(*(corr[min(j, len(corr) - 1)] * 100))
        print(f"{t:5.1f}   {cols[0]}     {cols[1]}      {dp[0]:+6.2f} {dp[1]:+6.2f}       {c}")


def _heights(logs, plant, ctx, times) -> None:
    """--heights: per time, each foot's contact reference point height (support_geometry.
    feet_state), estimated and true, and the pelvis's roll and pitch, estimate minus truth."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RollPitchYaw

    from m2v2.control.support_geometry import feet_state

    t_true, t_est = logs.t("plant_state"), logs.t("estimated_state")

    def read(x):
        plant.SetPositionsAndVelocities(ctx, x)
        roll, pitch, _ = RollPitchYaw(Quaternion(x[:4] / np.linalg.norm(x[:4]))).vector()
        return feet_state(plant, ctx).reference[:, 2] * 1e3, roll * 1e3, pitch * 1e3

    print("t [s]    left sole est true [mm]   right sole est true [mm]   pelvis roll, pitch error [mrad]")
    for t in times:
        if t > t_true[-1]:
            print(f"{t:6.3f}   (the run ended at {t_true[-1]:.2f} s)")
            continue
        z, roll, pitch = read(logs["plant_state"][int(np.searchsorted(t_true, t))])
        ze, roll_e, pitch_e = read(logs["estimated_state"][int(np.searchsorted(t_est, t))])
        print(f"{t:6.3f}   {ze[0]:+7.1f} {z[0]:+7.1f}           {ze[1]:+7.1f} {z[1]:+7.1f}            "
              f"{roll_e - roll:+6.1f} {pitch_e - pitch:+6.1f}")


if __name__ == "__main__":
    main()
