"""The yaw estimate in a run's logs: the estimated pelvis yaw's error over time, and how much
the true stance feet turn in each single and double support (the phases from the
controller's `legs_in_stance`).

    python benchmarks/yaw_drift.py OUT_DIR [--times 1 8 16 20 24] [--phases] [--until T]

OUT_DIR: a `m2v2 simulate` output folder (logs.npz with `plant_state`, `estimated_state`,
`legs_in_stance`). Prints the pelvis yaw error (estimate minus truth) [mrad] at the given
times and the stance feet's (what turns the steps: the estimate's rotation about the
vertical, which a tilt error leaves out of the pelvis's yaw angle), then per phase kind
(single support: the stance foot; double support: the landing foot and the other) the
count, mean and mean absolute true yaw change [mrad] and the largest. --phases lists every
phase; --until T counts only the phases that end by T [s] (to leave a fall's out).
"""

import argparse
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def quaternion_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw [rad] (ZYX) of quaternions q (..., 4) [w, x, y, z]."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def stance_phases(t: np.ndarray, stance: np.ndarray) -> list[tuple[float, float, tuple[bool, bool]]]:
    """The runs of constant `stance` (N, 2) (> 0.5: in stance) at times t (N,) [s]: (start,
    end, (left, right)) for each, flight phases left out."""
    s = stance > 0.5
    change = np.flatnonzero(np.any(s[1:] != s[:-1], axis=1)) + 1
    bounds = [0, *change.tolist(), len(t) - 1]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        legs = (bool(s[a, 0]), bool(s[a, 1]))
        if any(legs) and b > a:
            out.append((float(t[a]), float(t[b]), legs))
    return out


def main(argv=None) -> None:
    from m2v2.analysis.signal_logs import SignalLogs
    from m2v2.control.support_geometry import controller_plant
    from m2v2.model import FOOT_BODIES, Side

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out")
    parser.add_argument("--times", type=float, nargs="+", default=[1.0, 8.0, 16.0, 20.0, 24.0])
    parser.add_argument("--phases", action="store_true")
    parser.add_argument("--until", type=float, default=float("inf"))
    args = parser.parse_args(argv)
    logs = SignalLogs.load(pathlib.Path(args.out) / "logs.npz")
    plant = controller_plant()
    ctx = plant.CreateDefaultContext()
    feet = [plant.GetBodyByName(FOOT_BODIES[s]) for s in Side]
    t_true, x_true = logs.t("plant_state"), logs["plant_state"]
    t_est, x_est = logs.t("estimated_state"), logs["estimated_state"]
    err = quaternion_yaw(x_est[:, :4]) - np.interp(t_est, t_true, quaternion_yaw(x_true[:, :4]))
    def foot_yaws(i, x=x_true):
        plant.SetPositionsAndVelocities(ctx, x[i])
        return [plant.EvalBodyPoseInWorld(ctx, f).rotation().ToRollPitchYaw().yaw_angle() for f in feet]

    stance = logs["legs_in_stance"]
    print("t [s]   pelvis yaw error [mrad]   stance feet's yaw error [mrad] (left, right)")
    for t in args.times:
        if t > t_est[-1]:
            print(f"{t:5.1f}   (the run ended at {t_est[-1]:.2f} s)")
            continue
        j = int(np.searchsorted(t_est, t))
        i = int(min(np.searchsorted(t_true, t), len(t_true) - 1))
        ye, yt = foot_yaws(j, x_est), foot_yaws(i)
        on = stance[min(int(np.searchsorted(logs.t("legs_in_stance"), t)), len(stance) - 1)] > 0.5
        feet_err = "  ".join(f"{1e3 * (ye[s] - yt[s]):+7.2f}" if on[s] else "(swing)" for s in Side)
        print(f"{t:5.1f}   {1e3 * err[j]:+7.2f}                   {feet_err}")

    def at(t):
        return int(min(np.searchsorted(t_true, t), len(t_true) - 1))

    kinds = {"single support, the stance foot": [], "double support, the landing foot": [],
             "double support, the other foot": []}
    previous = (True, True)
    for start, end, legs in stance_phases(logs.t("legs_in_stance"), logs["legs_in_stance"]):
        if end > args.until:
            break
        y0, y1 = foot_yaws(at(start)), foot_yaws(at(end))
        for s in Side:
            if legs[s]:
                kind = ("single support, the stance foot" if not all(legs) else
                        "double support, the other foot" if previous[s] else "double support, the landing foot")
                d = float(np.angle(np.exp(1j * (y1[s] - y0[s]))))
                kinds[kind].append(d)
                if args.phases:
                    print(f"  {start:7.3f}-{end:7.3f} s  {kind:34s} {Side(s).name.lower():5s} {1e3 * d:+7.2f} mrad")
        previous = legs
    for kind, d in kinds.items():
        d = np.array(d) * 1e3
        if d.size:
            print(f"{kind}: {d.size} phases, true yaw change mean {d.mean():+.2f}, "
                  f"mean |.| {np.abs(d).mean():.2f}, largest |.| {np.abs(d).max():.2f} mrad")

if __name__ == "__main__":
    main()
