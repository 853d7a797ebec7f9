"""Figures of merit computed from scenario logs (used by tests, benchmarks and notebooks)."""

from dataclasses import dataclass

import numpy as np

from m2v2.estimation.imu_estimator import quaternion_to_rotation
from m2v2.analysis.signal_logs import SignalLogs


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
