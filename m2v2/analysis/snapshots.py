"""The robot drawn from its logged state: stick figures for time-lapses (Figs. 16, 21).

Each snapshot is the plant at one logged [q; v]: a segment from every joint's parent body to
its child body (the legs' links), the pelvis as the segment between the hips, and each sole's
outline. Drawn in a side view (x-z) or from above (x-y), on any matplotlib Axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from m2v2.model import FOOT_BODIES, Side, sole_corners_in_foot

_SOLE = sole_corners_in_foot()
_VIEWS = {"side": (0, 2), "top": (0, 1)}


@dataclass
class Snapshot:
    """The robot at one instant: links (n, 2, 3) [m, world] as segment end points, soles
    (2, 4, 3) [m, world] as corner loops (Side order)."""

    links: np.ndarray
    soles: np.ndarray


class SnapshotMaker:
    """Computes Snapshots of `plant` (bodies and joints looked up once)."""

    def __init__(self, plant: MultibodyPlant):
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        instance = plant.GetModelInstanceByName("m2v2")
        self._pairs = []
        for j in plant.GetJointIndices(instance):
            joint = plant.get_joint(j)
            if joint.num_velocities() == 1:   # the revolute leg joints (not the floating base)
                self._pairs.append((joint.parent_body(), joint.child_body()))
        self._feet = [plant.GetBodyByName(FOOT_BODIES[s], instance) for s in Side]

    def __call__(self, state: np.ndarray) -> Snapshot:
        """The Snapshot at `state` ([q; v] of the plant's layout, or just q)."""
        plant, ctx = self._plant, self._context
        plant.SetPositions(ctx, np.asarray(state)[:plant.num_positions()])
        links = []
        for parent, child in self._pairs:
            a = plant.EvalBodyPoseInWorld(ctx, parent).translation()
            b = plant.EvalBodyPoseInWorld(ctx, child).translation()
            if np.linalg.norm(a - b) > 1e-6:      # coincident frames (hip yaw/roll) draw nothing
                links.append((a, b))
        soles = np.array([plant.EvalBodyPoseInWorld(ctx, f).multiply(_SOLE.T).T for f in self._feet])
        return Snapshot(np.array(links), soles)


def draw_snapshot(ax, snap: Snapshot, view: str = "side", color="k", alpha: float = 1.0, lw: float = 1.5) -> None:
    """Draws `snap` on `ax` in `view` ('side': x-z, 'top': x-y)."""
    i, j = _VIEWS[view]
    for a, b in snap.links:
        ax.plot([a[i], b[i]], [a[j], b[j]], color=color, alpha=alpha, lw=lw, solid_capstyle="round")
    for sole in snap.soles:
        loop = np.vstack([sole, sole[:1]])
        ax.plot(loop[:, i], loop[:, j], color=color, alpha=alpha, lw=lw)


def draw_time_lapse(ax, plant: MultibodyPlant, times: np.ndarray, states: np.ndarray, every: float,
                    view: str = "side", cmap: str = "viridis") -> list[float]:
    """Draws a snapshot of the logged `states` (rows at `times` [s]) every `every` s, coloured
    from early to late; returns the snapshot times."""
    import matplotlib

    maker = SnapshotMaker(plant)
    picks = np.arange(times[0], times[-1] + 1e-9, every)
    colors = matplotlib.colormaps[cmap](np.linspace(0, 0.9, len(picks)))
    for t, c in zip(picks, colors):
        draw_snapshot(ax, maker(states[np.searchsorted(times, t).clip(0, len(times) - 1)]), view, color=c)
    ax.set_aspect("equal")
    return list(picks)
