"""What a run did, read off its logs: a timeline of the controller state, the legs in stance,
the true pelvis yaw, each foot's true pose, the ICP (ground truth, estimate and desired), the
desired and measured CoP and, where logged, the swing's expected time to touchdown; with
--detail, a second line per time: the step target, the swing foot's desired position, whether
the step has been moved, each stance leg's support fraction and virtual toe point in its true
foot's frame (from the contact reference point, x toward the toe, y to the foot's left; the
sole is +-0.110 x +-0.055 m), the body torque, W_comp's torque and the hip yaw torques asked
of each leg and, on one foot, the yaw moment the sole must hold about the desired CoP and the
sole's limit there (from the estimated state, as the stance controller sees it) and how close
across the stance foot's heading the capture region comes to its reference point; or, with
--swings, one line per swing, and when the step was moved in it, and with --every DT, the
largest landing lead of the swing (footstep_calculator.landing_lead: how far the step lies
ahead of the farthest the ICP can get by the landing) over its single support sampled every
DT, from the estimated feet and ICP as the controller saw them, for the swing's logged time to
touchdown, omega0 from the true CoM height and the scenario's stance polygon_shrink; and the
largest sideways offset of a step not counted as moved from its plan (a capture region's
projection below moved_threshold, or any rule that widens a step), with when it began.

    python benchmarks/log_timeline.py OUT_DIR --start T0 --end T1 [--every DT] [--detail]
    python benchmarks/log_timeline.py OUT_DIR --swings [--every DT]

OUT_DIR: a `m2v2 simulate` output folder (logs.npz with `plant_state`, `controller_state`,
`legs_in_stance`, `icp`, `desired_icp`, `com_true`, `com_velocity_true`, `desired_cop`,
`measured_cop`, `joint_state`; `time_to_touchdown` if there). The feet's poses are the
controller plant's forward kinematics of the true state; the true ICP is com + v / omega with
omega = sqrt(g / z_com). --swings lists each swing's start (a leg leaving stance while the
other stands), the swing leg's knee angle then [rad] and how far its foot rose [m] over the
next 0.5 s or until the next swing. --detail reads `step_target`, `swing_foot_desired`,
`step_moved`, `leg_support_fractions`, `virtual_toe_points`, `body_torque`, `w_comp`, `fz`, `estimated_state` and
`desired_torque` too. The readings of falls in BUILD_NOTES.md (the walking
Monte Carlo's cases, the stepping-stone courses) come from here.
"""

import argparse
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> None:
    from pydrake.math import RollPitchYaw

    from m2v2.analysis.signal_logs import SignalLogs
    from m2v2.control.support_geometry import controller_plant, feet_state
    from m2v2.experiments.scenario import load_scenario
    from m2v2.model import FOOT_BODIES, GRAVITY, LEG_JOINTS, PELVIS, Side

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out")
    parser.add_argument("--start", type=float, default=0.0)
    parser.add_argument("--end", type=float, default=math.inf)
    parser.add_argument("--every", type=float, default=0.05)
    parser.add_argument("--swings", action="store_true")
    parser.add_argument("--detail", action="store_true")
    args = parser.parse_args(argv)
    logs = SignalLogs.load(pathlib.Path(args.out) / "logs.npz")
    # The yaw limit --detail prints is the run's own (its scenario's stance parameters).
    stance_params = (load_scenario(pathlib.Path(args.out) / "scenario.yaml").controller.stance
                     if args.detail or args.swings else None)
    plant = controller_plant()
    ctx = plant.CreateDefaultContext()
    feet = [plant.GetBodyByName(FOOT_BODIES[s]) for s in Side]
    pelvis = plant.GetBodyByName(PELVIS)
    t_x, X = logs.t("plant_state"), logs["plant_state"]
    t_c, state, legs = logs.t("controller_state"), logs["controller_state"][:, 0], logs["legs_in_stance"]
    knee = LEG_JOINTS.index("knee")

    def at(t_series, t):
        return min(int(np.searchsorted(t_series, t)), len(t_series) - 1)

    def foot_poses(i):
        plant.SetPositionsAndVelocities(ctx, X[i])
        return [plant.EvalBodyPoseInWorld(ctx, f) for f in feet]

    if args.swings:
        # A swing starts where a leg leaves stance with the other in it (from double support,
        # or straight from the other leg's swing when a touchdown lifts the rear foot at once).
        starts = [(t_c[j], leg) for j in range(1, len(t_c)) for leg in (0, 1)
                  if legs[j - 1][leg] > 0.5 and legs[j][leg] < 0.5 and legs[j][1 - leg] > 0.5]
        for n, (t, leg) in enumerate(starts):
            end = min(starts[n + 1][0] if n + 1 < len(starts) else t_x[-1], t + 0.5)
            rows = range(at(t_x, t), at(t_x, end) + 1)
            z = [foot_poses(i)[leg].translation()[2] for i in rows]
            q = logs["joint_state"][at(logs.t("joint_state"), t)][6 * leg + knee]
            moved = ""
            if "step_moved" in logs.data:
                t_m, m = logs.t("step_moved"), logs["step_moved"][:, 0] > 0.5
                hit = np.flatnonzero(m[at(t_m, t):at(t_m, end) + 1])
                moved = f"  step moved from {t_m[at(t_m, t) + hit[0]]:.3f} s" if len(hit) else ""
            lead = _largest_landing_lead(logs, at, plant, ctx, t, end, 1 - leg, args.every, stance_params)
            print(f"{t:7.3f} s  {Side(leg).name.lower():5s} swing  knee {q:+.2f} rad  foot rose "
                  f"{max(z) - z[0]:.3f} m{moved}{lead}{_unmoved_across(logs, at, t, end)}")
        return
    icp, t_icp = logs["icp"], logs.t("icp")
    com, vcom, t_com = logs["com_true"], logs["com_velocity_true"], logs.t("com_true")
    cop, t_cop = logs["desired_cop"], logs.t("desired_cop")
    mcop, t_mcop = logs["measured_cop"], logs.t("measured_cop")
    dicp, t_dicp = logs["desired_icp"], logs.t("desired_icp")
    # The swing's expected landing (logged since 2026-12-21; older logs lack it).
    ttd = (logs["time_to_touchdown"], logs.t("time_to_touchdown")) if "time_to_touchdown" in logs.data else None
    end = min(args.end, t_x[-1])
    for t in np.arange(args.start, end + 1e-9, args.every):
        i, j = at(t_x, t), at(t_c, t)
        poses = foot_poses(i)
        yaw = RollPitchYaw(plant.EvalBodyPoseInWorld(ctx, pelvis).rotation()).yaw_angle()
        line = f"{t:7.3f} state {int(state[j])} legs {legs[j].astype(int)} pelvis yaw {yaw:+.3f} "
        for s, X_WF in zip(Side, poses):
            p, r = X_WF.translation(), RollPitchYaw(X_WF.rotation()).vector()
            line += f"{s.name[0]} ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.3f}) rpy ({r[0]:+.2f}, {r[1]:+.2f}, {r[2]:+.2f}) "
        k = at(t_com, t)
        true_icp = com[k][:2] + vcom[k][:2] / math.sqrt(GRAVITY / com[k][2])
        e, c, m = icp[at(t_icp, t)], cop[at(t_cop, t)], mcop[at(t_mcop, t)]
        d = dicp[at(t_dicp, t)]
        line += (f"icp true ({true_icp[0]:.3f}, {true_icp[1]:.3f}) est ({e[0]:.3f}, {e[1]:.3f}) "
                 f"desired ({d[0]:.3f}, {d[1]:.3f}) "
                 f"cop desired ({c[0]:.3f}, {c[1]:.3f}) measured ({m[0]:.3f}, {m[1]:.3f})")
        if ttd is not None:
            line += f" touchdown in {float(ttd[0][at(ttd[1], t)][0]):.3f} s"
        print(line)
        if args.detail:
            true_feet = feet_state(plant, ctx)
            # The yaw moment about the CoP from what the controller saw: the estimated state.
            plant.SetPositionsAndVelocities(ctx, logs["estimated_state"][at(logs.t("estimated_state"), t)])
            seen = (feet_state(plant, ctx), plant.EvalBodyPoseInWorld(ctx, pelvis).translation(), stance_params)
            print("        " + _detail(logs, at, t, true_feet, legs[j], Side, seen))


def _largest_landing_lead(logs, at, plant, ctx, t0: float, t1: float, stance: int, every: float,
                          stance_params) -> str:
    """--swings' landing lead: the largest over the swing's single support on `stance`, from
    t0 to t1 [s] every `every` [s] (see the module's docstring); '' when not logged."""
    from m2v2.control.footsteps import reference_offset
    from m2v2.control.support_geometry import feet_state
    from m2v2.control.walking.footstep_calculator import landing_lead
    from m2v2.model import GRAVITY

    if "time_to_touchdown" not in logs.data or "step_target" not in logs.data:
        return ""
    t_legs, legs = logs.t("legs_in_stance"), logs["legs_in_stance"]
    leads = []
    for t in np.arange(t0, t1, every):
        T = float(logs["time_to_touchdown"][at(logs.t("time_to_touchdown"), t)][0])
        x, y, yaw = logs["step_target"][at(logs.t("step_target"), t)]
        if not (math.isfinite(T) and math.isfinite(x)) or legs[at(t_legs, t)].sum() != 1:
            continue
        plant.SetPositionsAndVelocities(ctx, logs["estimated_state"][at(logs.t("estimated_state"), t)])
        feet = feet_state(plant, ctx)
        z = float(logs["com_true"][at(logs.t("com_true"), t)][2])
        R = feet.rotation[stance]
        leads.append(landing_lead(np.array((x, y)) + reference_offset(yaw), logs["icp"][at(logs.t("icp"), t)],
                                  feet.vertices(stance), math.atan2(R[1, 0], R[0, 0]), math.sqrt(GRAVITY / z), T,
                                  stance_params.polygon_shrink))
    return f"  landing lead at most {max(leads):+.3f} m" if leads else ""


def _unmoved_across(logs, at, t0: float, t1: float) -> str:
    """--swings' sideways adjustment: the largest offset, across the planned step's heading,
    of the step target's contact reference point from the planned step while the step is not
    counted as moved, from t0 to t1 [s], and when it first exceeded 5 mm ('' when it never
    did, or is not logged)."""
    from m2v2.control.footsteps import reference_offset

    if not {"step_target", "planned_step", "step_moved"} <= set(logs.data):
        return ""
    t_s = logs.t("step_target")
    rows = range(at(t_s, t0), at(t_s, t1) + 1)
    found = []
    for i in rows:
        x, y, yaw = logs["step_target"][i]
        px, py, pyaw = logs["planned_step"][i]
        if logs["step_moved"][i, 0] > 0.5 or not (math.isfinite(x) and math.isfinite(px)):
            continue
        rx, ry = np.array((x, y)) + reference_offset(yaw)
        across = -math.sin(pyaw) * (rx - px) + math.cos(pyaw) * (ry - py)
        if abs(across) > 0.005:
            found.append((float(t_s[i]), across))
    if not found:
        return ""
    first, _ = found[0]
    _, largest = max(found, key=lambda f: abs(f[1]))
    return f"  unmoved step off its plan across by up to {largest:+.3f} m from {first:.3f} s"


def _detail(logs, at, t: float, feet, stance, Side, seen) -> str:
    """--detail's line at time t [s]; `feet` the FeetState of the true state then, `seen` the
    estimated state's (FeetState, pelvis position) and the run's StanceParams: on one foot, the yaw moment the sole must
    hold about the desired CoP's vertical (the leg wrench of Eqs. 7-10 for the logged f_z and
    body torque, the CoP as its VTP) and the limit the sole's yaw friction puts on it."""
    from m2v2.control.stance_controller import sole_yaw_moment, stance_yaw_limit

    def row(name):
        return logs[name][at(logs.t(name), t)]

    target, desired = row("step_target"), row("swing_foot_desired")
    line = (f"step target ({target[0]:.3f}, {target[1]:.3f}) swing desired ({desired[0]:.3f}, "
            f"{desired[1]:.3f}, {desired[2]:.3f}) moved {int(row('step_moved')[0] > 0.5)}")
    fractions, vtp = row("leg_support_fractions"), row("virtual_toe_points")
    for s in Side:
        if stance[s] > 0.5:
            R, o = feet.rotation[s][:2, :2], feet.reference[s, :2]
            u, v = R.T @ (vtp[2 * s:2 * s + 2] - o)
            line += f" {s.name[0]} support {fractions[s]:.2f} vtp in foot ({u:+.3f}, {v:+.3f})"
    body, comp, tau = row("body_torque"), row("w_comp"), row("desired_torque")
    line += (f" body torque ({body[0]:+.1f}, {body[1]:+.1f}, {body[2]:+.1f}) W_comp torque "
             f"({comp[0]:+.1f}, {comp[1]:+.1f}, {comp[2]:+.1f}) hip yaw L {tau[0]:+.1f} R {tau[6]:+.1f} N m")
    if stance.sum() == 1 and "fz" in logs.data:
        s = Side(int(np.argmax(stance)))
        est, p_body, params = seen
        cop, fz = row("desired_cop"), float(row("fz")[0])
        sole = (float(cop[0]), float(cop[1]), float(est.reference[s, 2]))
        moment = sole_yaw_moment(fz, body, est.rotation[s], sole, p_body)
        limit = stance_yaw_limit(params, fz, cop, est.reference[s], est.rotation[s])
        line += f" yaw about the CoP {moment:+.1f} N m (sole limit {limit:.1f})"
        if "capture_region_vertices" in logs.data:
            # How close the capture region comes to the stance foot's reference point across
            # its heading, to the swing side (a step's reference point may go no closer than
            # min_step_width).
            v = row("capture_region_vertices")[1:].reshape(-1, 2)
            v = v[np.isfinite(v).all(axis=1)]
            if len(v):
                R = est.rotation[s]
                across = (v - est.reference[s, :2]) @ R[:2, 1] * s.other.sign
                line += f" region within {across.min():.3f} m of the stance foot across"
    return line


if __name__ == "__main__":
    main()
