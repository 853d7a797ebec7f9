"""The walking command: desired walking speed and direction as a schedule over time
(Sec. 4.3.2, 4.5.3: v_des and the desired walking direction)."""

from dataclasses import dataclass, field

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from m2v2 import params as check


@dataclass
class WalkCommand:
    """One keyframe of the schedule: at `time` [s], walk at `speed` [m/s] (forward, along the
    walking direction; 0 stops) toward `heading` [rad] (world yaw of the walking direction)."""

    time: float = 0.0
    speed: float = 0.0
    heading: float = 0.0


@dataclass
class WalkSchedule:
    """Keyframes, linearly interpolated in between and held after the last (e.g. stand, speed
    up, walk, turn, slow down, stop). An empty schedule stands still."""

    keyframes: list[WalkCommand] = field(default_factory=list)

    def validate(self, where: str = "commands") -> None:
        """Raises ValueError naming the bad keyframe by its YAML path."""
        last = -np.inf
        for i, k in enumerate(self.keyframes):
            here = f"{where}.keyframes[{i}]"
            check.nonnegative(here, "time", k.time)
            check.number(here, "speed", k.speed, lo=0.0, hi=2.0)
            check.number(here, "heading", k.heading)
            if k.time <= last:
                raise ValueError(f"{here}.time: keyframes must be in increasing time, got {k.time:g} "
                                 f"after {last:g}")
            last = k.time

    def trajectory(self) -> PiecewisePolynomial:
        """[speed, heading] over time as a first-order hold (Drake's TrajectorySource plays it)."""
        frames = self.keyframes or [WalkCommand()]
        times = [k.time for k in frames]
        values = np.array([[k.speed, k.heading] for k in frames]).T
        if len(frames) == 1:
            times, values = [times[0], times[0] + 1.0], np.hstack([values, values])
        return PiecewisePolynomial.FirstOrderHold(times, values)

    def at(self, t: float) -> tuple[float, float]:
        """(speed [m/s], heading [rad]) at time t, held constant outside the keyframes."""
        traj = self.trajectory()
        t = min(max(t, traj.start_time()), traj.end_time())
        speed, heading = traj.value(t)[:, 0]
        return float(speed), float(heading)
