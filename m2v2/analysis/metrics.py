"""Figures of merit computed from scenario logs (used by tests, benchmarks and notebooks)."""

from dataclasses import dataclass

import numpy as np

from m2v2.analysis.signal_logs import SignalLogs
from m2v2.estimation.imu_estimator import quaternion_to_rotation


@dataclass
class EstimatorErrors:
    """Estimate minus truth over a window: tilt_max [rad] (angle between the estimated and
    true pelvis z-axes), com_xy_max [m] (horizontal CoM error), com_velocity_rms [m/s]
    (RMS over time of the horizontal CoM velocity error norm)."""

    tilt_max: float
    com_xy_max: float
    com_velocity_rms: float


def estimator_errors(logs: SignalLogs, t_start: float = 0.01, t_end: float = np.inf) -> EstimatorErrors:
    """Compares the estimator's logs with the ground truth logged beside them, t in [t_start, t_end]."""
    t = logs.t("com_true")
    window = (t >= t_start) & (t <= t_end)
    truth, est = logs["plant_state"][window], logs["estimated_state"][window]
    tilt = [np.arccos(np.clip(quaternion_to_rotation(a[:4])[:, 2] @ quaternion_to_rotation(b[:4])[:, 2], -1, 1))
            for a, b in zip(truth, est)]
    com_err = logs["com_estimated"][window, :2] - logs["com_true"][window, :2]
    vel_err = logs["com_velocity_estimated"][window, :2] - logs["com_velocity_true"][window, :2]
    return EstimatorErrors(tilt_max=float(np.max(tilt)),
                           com_xy_max=float(np.max(np.linalg.norm(com_err, axis=1))),
                           com_velocity_rms=float(np.sqrt(np.mean(np.sum(vel_err ** 2, axis=1)))))


def first_state_window(logs: SignalLogs, state: int, after: float) -> tuple[float, float] | None:
    """(start, end) [s] of the first stretch of the logged `controller_state` equal to `state`
    (a ControllerState) that begins after `after` [s]: from its first sample to the first
    sample in another state (the log's last time if it is never left); None if there is none.
    The benchmarks time their pushes by it (a phase of a swing of an unpushed run)."""
    t, s = logs.t("controller_state"), logs["controller_state"][:, 0].astype(int)
    on = s == int(state)
    begins = np.flatnonzero(on[1:] & ~on[:-1]) + 1
    begins = begins[t[begins] > after]
    if not len(begins):
        return None
    i0 = int(begins[0])
    left = np.flatnonzero(~on[i0:])
    return float(t[i0]), float(t[i0 + int(left[0])] if len(left) else t[-1])


@dataclass
class Touchdown:
    """One landing: when [s], which foot (Side value), where its ankle truly was (x, y) [m] and
    the step target it was aimed at (x, y) [m], both in the stance foot's frame (its ankle,
    its yaw) -- the landing from the true state, the target from the estimate the controller
    planned it in -- so that the estimate's drift in the world, which the robot cannot see
    and which does not move it, is not counted; error [m] is their distance."""

    time: float
    side: int
    ankle: np.ndarray
    target: np.ndarray

    @property
    def error(self) -> float:
        """Distance [m] from the step target to where the ankle landed."""
        return float(np.linalg.norm(self.ankle - self.target))


@dataclass
class WalkingMetrics:
    """Figures of merit of a walking run, on ground truth (Sec. 5.2).

    steps: touchdowns counted; walking_time [s]: from the first lift-off to the last touchdown;
    distance [m]: of the CoM over that time; average_speed [m/s] = distance / walking_time;
    heading_change [rad]: of the pelvis from start to end; heading_drift_max [rad]: its largest
    change from the start while walking, up to the touchdown before the last (for a straight
    walk); lateral_drift [m]: the CoM's final offset from the start's walking line (for a
    straight walk); touchdowns: every landing with its error; icp_error_rms [m]: estimated vs
    true ICP relative to the feet in stance (each from its own state), RMS while walking."""

    steps: int
    walking_time: float
    distance: float
    average_speed: float
    heading_change: float
    lateral_drift: float
    touchdowns: list[Touchdown]
    icp_error_rms: float
    heading_drift_max: float = 0.0

    @property
    def touchdown_error_max(self) -> float:
        """The largest touchdown error [m] (0 without steps)."""
        return max((d.error for d in self.touchdowns), default=0.0)


def walking_metrics(logs: SignalLogs, plant, omega0: float) -> WalkingMetrics:
    """Walking figures of merit from a run's logs; `plant` is a MultibodyPlant of M2V2 (for
    the true ankle positions from `plant_state`), omega0 [1/s] the LIPM's."""
    from m2v2.control.gait import ControllerState
    from m2v2.model import FOOT_BODIES, PELVIS

    t = logs.t("controller_state")
    states = [ControllerState(int(s)) for s in logs["controller_state"][:, 0]]
    steps_taken = logs["steps_taken"][:, 0]
    landed = np.where(np.diff(steps_taken) > 0)[0] + 1
    moving = np.where([s != ControllerState.STOP_IN_DOUBLE_SUPPORT for s in states])[0]
    ctx = plant.CreateDefaultContext()
    feet = [plant.GetBodyByName(name).body_frame() for name in FOOT_BODIES]
    pelvis = plant.GetBodyByName(PELVIS)
    touchdowns = []
    x, x_est = logs["plant_state"], logs["estimated_state"]
    W = plant.world_frame()

    def in_foot(state, side, point_xy):
        """point_xy (world) in foot `side`'s ankle frame, by its yaw, at `state`."""
        plant.SetPositionsAndVelocities(ctx, state)
        X = plant.CalcRelativeTransform(ctx, W, feet[side])
        R = X.rotation().matrix()
        yaw = np.arctan2(R[1, 0], R[0, 0])
        c, s_ = np.cos(yaw), np.sin(yaw)
        d = np.asarray(point_xy) - X.translation()[:2]
        return np.array([c * d[0] + s_ * d[1], -s_ * d[0] + c * d[1]])

    for k in landed:
        stance = states[k - 1].support_side
        side = int(stance.other)   # the leg that was swinging
        plant.SetPositionsAndVelocities(ctx, x[k])
        ankle = plant.CalcRelativeTransform(ctx, W, feet[side]).translation()[:2]
        touchdowns.append(Touchdown(float(t[k]), side, in_foot(x[k], int(stance), ankle),
                                    in_foot(x_est[k - 1], int(stance), logs["step_target"][k - 1, :2])))
    if len(moving) == 0 or len(landed) == 0:
        return WalkingMetrics(0, 0.0, 0.0, 0.0, 0.0, 0.0, touchdowns, float("nan"))
    k0, k1 = moving[0], landed[-1]
    com = logs["com_true"]
    distance = float(np.linalg.norm(com[k1, :2] - com[k0, :2]))
    walking_time = float(t[k1] - t[k0])

    def pelvis_yaw(k):
        plant.SetPositionsAndVelocities(ctx, x[k])
        R = plant.EvalBodyPoseInWorld(ctx, pelvis).rotation().matrix()
        return float(np.arctan2(R[1, 0], R[0, 0]))

    yaw0 = pelvis_yaw(0)
    heading = float(np.arctan2(np.sin(pelvis_yaw(len(t) - 1) - yaw0), np.cos(pelvis_yaw(len(t) - 1) - yaw0)))
    line = np.array([-np.sin(yaw0), np.cos(yaw0)])
    lateral = float((com[-1, :2] - com[0, :2]) @ line)
    drift_end = landed[-2] if len(landed) > 1 else k1
    drift = max((abs(float(np.arctan2(np.sin(pelvis_yaw(k) - yaw0), np.cos(pelvis_yaw(k) - yaw0))))
                 for k in range(k0, drift_end + 1, max(1, (drift_end - k0) // 200))), default=0.0)
    icp_true = com[:, :2] + logs["com_velocity_true"][:, :2] / omega0
    stance = logs["legs_in_stance"] > 0.5
    err = []
    for k in range(k0, k1 + 1, 5):   # every 5th sample: the feet need the kinematics
        legs = np.flatnonzero(stance[k])
        if len(legs) == 0:
            continue
        rel = []
        for state in (x_est[k], x[k]):
            plant.SetPositionsAndVelocities(ctx, state)
            rel.append(np.mean([plant.CalcRelativeTransform(ctx, W, feet[i]).translation()[:2] for i in legs], axis=0))
        err.append(np.linalg.norm((logs["icp"][k] - rel[0]) - (icp_true[k] - rel[1])))
    err = np.array(err)
    return WalkingMetrics(len(landed), walking_time, distance, distance / walking_time if walking_time > 0 else 0.0,
                          heading, lateral, touchdowns, float(np.sqrt(np.mean(err ** 2))), drift)
