"""Figures of merit of a walk over stepping stones (Sec. 5.2, Fig. 21), on ground truth: where
each foot landed, how much of its sole overhung its stone at touchdown, and whether the course
was crossed (both feet on the last stone, the end pad, standing)."""

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from m2v2.analysis.signal_logs import SignalLogs
from m2v2.control.support_geometry import FeetBodies, feet_state
from m2v2.terrain import sole_overhang, stone_tops


@dataclass
class StoneTouchdown:
    """One landing: time [s], side (Side value of the landing foot), the true sole polygon
    (world x-y [m]) `settle` s after touchdown, and the fraction of its area off the stones."""

    time: float
    side: int
    sole: Polygon
    overhang: float


@dataclass
class SteppingStoneMetrics:
    """touchdowns: every landing; crossed: the run ended standing with both feet on the end
    pad (the course's last stone); stones_reached: how many of the course's stones (the pads
    excluded) a foot landed on."""

    touchdowns: list[StoneTouchdown]
    crossed: bool
    stones_reached: int

    @property
    def overhang_max(self) -> float:
        """The largest touchdown overhang (fraction of sole area; 0 without steps)."""
        return max((d.overhang for d in self.touchdowns), default=0.0)


def true_soles(plant, state: np.ndarray, bodies: FeetBodies | None = None) -> list[Polygon]:
    """The two soles (left, right) projected on the ground at plant state [q; v]."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, state)
    return feet_state(plant, ctx, bodies).polygons


def stepping_stone_metrics(logs: SignalLogs, plant, terrain, stood: bool, settle: float = 0.05) -> SteppingStoneMetrics:
    """From a run's logs (`plant_state`, `steps_taken`, `controller_state`), with `plant` a
    MultibodyPlant of M2V2 and `terrain` the scenario's SteppingStones; `stood`: the run
    ended without a fall. Each touchdown's sole is taken `settle` [s] after the controller
    saw it land (the foot flat on the stone)."""
    from m2v2.control.gait import ControllerState

    tops = stone_tops(terrain)
    course = tops[1:-1] if len(tops) > 2 else tops
    t = logs.t("steps_taken")
    steps = logs["steps_taken"][:, 0]
    states = [ControllerState(int(s)) for s in logs["controller_state"][:, 0]]
    x = logs["plant_state"]
    bodies = FeetBodies(plant)
    landed = np.where(np.diff(steps) > 0)[0] + 1
    touchdowns, reached = [], set()
    for k in landed:
        side = int(states[k - 1].support_side.other)
        j = min(len(t) - 1, int(np.searchsorted(t, t[k] + settle)))
        sole = true_soles(plant, x[j], bodies)[side]
        touchdowns.append(StoneTouchdown(float(t[k]), side, sole, sole_overhang(sole, tops)))
        reached.update(i for i, top in enumerate(course) if sole.intersects(top))
    end = tops[-1]
    final = true_soles(plant, x[-1], bodies)
    crossed = bool(stood and all(end.intersection(s).area > 0.5 * s.area for s in final))
    return SteppingStoneMetrics(touchdowns, crossed, len(reached))
