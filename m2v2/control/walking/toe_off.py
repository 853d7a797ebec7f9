"""Terminal stance (Sec. 4.1): the stance foot's CoP kept at its front edge, so its heel may rise.

The stance sub-controller keeps the CoP in the support polygon it is given; in terminal stance
it is given the stance foot cut to the strip along its toe edge. Numerics first
(`toe_strip`), then the thin LeafSystem that swaps that strip into the feet the stance
controller sees.
"""

from dataclasses import replace

import numpy as np
import shapely
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from m2v2.control.support_geometry import FeetState
from m2v2.model import SOLE_X


def toe_strip(corners: np.ndarray, depth: float) -> np.ndarray:
    """The strip of a sole within `depth` [m] of its toe edge, (4, 2) [m] counter-clockwise,
    from the sole's projected corners (4, 2) in the model's order (toe-left, heel-left,
    heel-right, toe-right: m2v2.model.sole_polygon_in_foot). `depth` at least the sole's
    length gives the whole sole back."""
    f = min(max(depth, 0.0) / (SOLE_X[1] - SOLE_X[0]), 1.0)
    toe_left, heel_left, heel_right, toe_right = np.asarray(corners, dtype=float)
    return np.array([toe_left, toe_left + f * (heel_left - toe_left),
                     toe_right + f * (heel_right - toe_right), toe_right])


def with_toe_strip(feet: FeetState, side: int, depth: float) -> FeetState:
    """`feet` with foot `side`'s sole replaced by its toe strip (polygon and corners)."""
    corners = feet.corners.copy()
    corners[side] = toe_strip(feet.corners[side], depth)
    polygons = list(feet.polygons)
    polygons[side] = shapely.Polygon(corners[side])
    return replace(feet, polygons=polygons, corners=corners)


class ToeOffSupport(LeafSystem):
    """The feet as the stance sub-controller should see them: in terminal stance, the stance
    foot cut to its toe strip (Sec. 4.1: "the CoP is constrained to the front edge of the
    stance foot, so that the heel may rise"); otherwise the feet as they are.

    Inputs:  `feet` (abstract FeetState, world), `toe_off` (1: > 0.5 in terminal stance),
             `support_side` (1: Side value of the stance foot, -1 none).
    Output:  `feet` (abstract FeetState). No state: a function of its inputs.
    `depth` [m]: the strip's depth from the toe edge (the walking task's toe_off_depth).
    """

    def __init__(self, depth: float):
        super().__init__()
        self._depth = depth
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._toe_off = self.DeclareVectorInputPort("toe_off", 1)
        self._side = self.DeclareVectorInputPort("support_side", 1)
        self.DeclareAbstractOutputPort("feet", lambda: AbstractValue.Make(None), self._calc)

    def _calc(self, context, value):
        feet = self._feet.Eval(context)
        if self._toe_off.Eval(context)[0] > 0.5:   # the side read only when it matters
            side = int(self._side.Eval(context)[0])
            if side >= 0 and feet.corners is not None:
                feet = with_toe_strip(feet, side, self._depth)
        value.set_value(feet)
