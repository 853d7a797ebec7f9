"""The walking controller's stepping-stone geometry (m2v2.control.stones) and the footstep
calculator's target on stones (port test)."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from shapely.geometry import Point, box

from m2v2.control.footsteps import reference_offset
from m2v2.control.stones import (
    StoneRegions,
    StoneSupport,
    allowable_on_stones,
    feet_on_stones,
    keep_on_stones,
    support_on_stones,
)
from m2v2.control.walking.footstep_calculator import WalkingFootstepCalculator, WalkingStepParams
from m2v2.model import Side
from m2v2.terrain import SteppingStones, Stone, foothold

from conftest import stepping_on_the_left


def _terrain():
    return SteppingStones(stones=[Stone([0.0, 0.0], [0.6, 0.6]), Stone([0.45, -0.1], [0.3, 0.24]),
                                  Stone([0.85, 0.1], [0.3, 0.24])])


def test_footholds_near_are_the_stones_shrunk_by_the_sole_and_margin():
    stones = StoneRegions(_terrain(), margin=0.02)
    holds = stones.footholds_near(0.45, -0.1, 0.1, 0.0)
    assert len(holds) == 1      # only the stone within reach (by bounding box)
    expected = foothold(Stone([0.45, -0.1], [0.3, 0.24]).polygon(), 0.0, 0.02)
    assert holds[0].symmetric_difference(expected).area < 1e-12
    assert holds[0].bounds == pytest.approx((0.45 - 0.02, -0.1 - 0.045, 0.45 + 0.02, -0.1 + 0.045))
    assert len(stones.footholds_near(0.45, -0.1, 1.0, 0.0)) == 3


def test_allowable_is_footholds_cut_to_the_no_cross_over_region():
    holds = [box(0, 0, 1, 1), box(2, 2, 3, 3)]
    A = allowable_on_stones([box(0.5, -5, 5, 5)], holds)
    assert len(A) == 2 and A[0].bounds == (0.5, 0.0, 1.0, 1.0)
    assert allowable_on_stones([box(10, 10, 11, 11)], holds) == []


def test_keep_on_stones_chooses_the_nearest_piece_and_stays_off_its_edge():
    near, far = box(0.0, 0.0, 0.04, 0.2), box(0.3, 0.0, 1.0, 1.0)    # near is thinner than 2 margins
    p = keep_on_stones(np.array([-0.1, 0.1]), [far, near], margin=0.03)
    assert near.covers(Point(p)) and 0.01 <= p[0] <= 0.03    # off its edge (half the margin), not on it
    assert keep_on_stones(np.array([-0.1, 0.1]), [far], margin=0.03, max_move=0.15) is None
    assert keep_on_stones(np.array([0.5, 0.5]), [], margin=0.03) == pytest.approx([0.5, 0.5])


def test_support_polygon_is_the_sole_cut_to_its_stone_when_it_overhangs(feet):
    left = feet.polygons[Side.LEFT]
    x0, y0, x1, y1 = left.bounds
    edge = 0.5 * (x0 + x1)     # a stone under the sole's back half only
    stones = StoneRegions(SteppingStones(stones=[Stone([edge - 0.3, y0 + 0.5 * (y1 - y0)], [0.6, 0.6])]))
    S = support_on_stones(feet.polygons, [True, False], stones)
    assert S.bounds == pytest.approx((x0, y0, edge, y1), abs=1e-9)
    # Off every stone (a wrong estimate, or a fall under way): the whole sole.
    nowhere = StoneRegions(SteppingStones(stones=[Stone([5.0, 5.0], [0.3, 0.3])]))
    assert support_on_stones(feet.polygons, [True, False], nowhere).equals(left)


def test_footstep_calculator_targets_capture_region_cut_to_the_footholds(feet):
    calc = WalkingFootstepCalculator(0.001, WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.02))
    ctx = stepping_on_the_left(calc, feet)
    ref = feet.reference[Side.LEFT, :2]
    # Two footholds for the right foot: one 6 cm short of the nominal step (0.3 ahead, 0.2
    # right), one far ahead; the capture region covers the back half of the near one only.
    near = box(ref[0] + 0.20, ref[1] - 0.25, ref[0] + 0.26, ref[1] - 0.17)
    far = box(ref[0] + 0.6, ref[1] - 0.25, ref[0] + 0.7, ref[1] - 0.15)
    C = box(ref[0] - 0.5, ref[1] - 0.5, ref[0] + 0.23, ref[1] + 0.5)
    calc.GetInputPort("foothold_regions").FixValue(ctx, AbstractValue.Make([far, near]))
    calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(C))
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.01)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    planned = out("planned_step")
    assert near.covers(Point(planned[:2]))               # the initial step moved onto the nearest stone
    target = out("step_target")
    step_ref = target[:2] + reference_offset(target[2])
    assert near.intersection(C).covers(Point(step_ref))  # and kept in capture region ∩ footholds
    # The capture region leaving every foothold near the step: the step is held, not thrown
    # onto a stone far away.
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(
        box(ref[0] + 0.55, ref[1] - 0.5, ref[0] + 0.8, ref[1] + 0.5)))
    sim.AdvanceTo(0.02)
    assert out("step_target") == pytest.approx(target)


def test_a_step_the_capture_region_moves_on_the_stones_is_a_recovery_step(feet):
    # After a push the capture region cut to the footholds leaves the planned step: the step
    # is moved onto the piece left, swung faster, and aimed at where the ICP is going.
    calc = WalkingFootstepCalculator(0.001, WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.02),
                                     omega0=3.13)
    ctx = stepping_on_the_left(calc, feet)
    ref = feet.reference[Side.LEFT, :2]
    hold = box(ref[0] + 0.25, ref[1] - 0.35, ref[0] + 0.45, ref[1] - 0.05)   # the right foot's stone
    calc.GetInputPort("foothold_regions").FixValue(ctx, AbstractValue.Make([hold]))
    calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(box(-5, -5, 5, 5)))
    calc.GetInputPort("icp").FixValue(ctx, ref + np.array([0.1, -0.05]))
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.0])
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.01)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    planned = out("planned_step")[:2]
    assert out("step_moved")[0] == 0.0 and out("swing_speed_scale")[0] == 1.0   # undisturbed
    C = box(ref[0] + 0.33, ref[1] - 0.12, ref[0] + 0.6, ref[1] + 0.5)          # pushed
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(C))
    calc.GetInputPort("icp").FixValue(sim.get_context(), ref + np.array([0.43, -0.06]))
    sim.AdvanceTo(0.02)
    target = out("step_target")
    step_ref = target[:2] + reference_offset(target[2])
    assert out("step_moved")[0] == 1.0 and out("swing_speed_scale")[0] == 2.0
    assert hold.intersection(C).covers(Point(step_ref))
    assert step_ref[0] - ref[0] > 0.40                        # toward the ICP, not the nearest point
    assert np.hypot(*(step_ref - planned)) > 0.1


def test_the_stance_controller_sees_an_overhanging_sole_cut_to_its_stone(feet):
    left = feet.polygons[Side.LEFT]
    x0, y0, x1, y1 = left.bounds
    edge = 0.5 * (x0 + x1)     # the stone ends under the left sole's middle; the right is on the pad
    stones = StoneRegions(SteppingStones(stones=[Stone([edge - 0.3, y0 + 0.5 * (y1 - y0)], [0.6, 0.6]),
                                                 Stone(list(feet.reference[Side.RIGHT, :2]), [0.5, 0.14])]))
    block = StoneSupport(stones)
    ctx = block.CreateDefaultContext()
    block.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    block.GetInputPort("legs_in_stance").FixValue(ctx, [1.0, 1.0])
    seen = block.GetOutputPort("feet").Eval(ctx)
    assert seen.polygons[Side.LEFT].bounds == pytest.approx((x0, y0, edge, y1), abs=1e-9)
    assert seen.polygons[Side.RIGHT].equals(feet.polygons[Side.RIGHT])
    assert seen.vertices(Side.LEFT) and max(x for x, _ in seen.vertices(Side.LEFT)) == pytest.approx(edge)
    # A swing foot is not cut; nothing overhangs: the feet themselves (the fast path).
    assert feet_on_stones(feet, [False, True], stones) is feet


def test_a_step_on_the_stones_never_goes_behind_the_stance_foot():
    """ahead_of_stance drops the pieces wholly behind the stance foot along the walking
    direction; step_pieces keeps the min_step_width pieces unless the next stone (the narrow
    piece nearest the nominal step) has none of them."""
    from m2v2.control.walking.footstep_calculator import ahead_of_stance, step_pieces
    behind, beside, ahead = box(-0.3, -0.3, -0.05, -0.1), box(-0.1, -0.3, 0.1, -0.1), box(0.3, -0.3, 0.4, -0.15)
    assert ahead_of_stance([behind, beside, ahead], np.array([0.0, 0.1]), 0.0) == [beside, ahead]
    # Walking along -x, "behind" is the other way.
    assert ahead_of_stance([behind, beside, ahead], np.array([0.0, 0.1]), np.pi) == [behind, beside]
    narrow_next = box(0.3, -0.14, 0.4, -0.11)
    assert step_pieces(np.array([0.35, -0.2]), [ahead], [ahead.union(narrow_next).envelope]) == ([ahead], False)
    far = box(0.9, -0.3, 1.0, -0.15)
    assert step_pieces(np.array([0.35, -0.2]), [far], [narrow_next, far]) == ([narrow_next, far], True)


def _course_103_like(lx, ly, next_offset):
    """Course 103 at 10.8 s: the left foot on its stone at (lx, ly), the stone the right foot
    left behind it, the next right stone `next_offset` [m] to the right of the left foot."""
    return SteppingStones(stones=[Stone([lx - 0.19, ly - 0.2], [0.30, 0.24]), Stone([lx, ly], [0.30, 0.24]),
                                  Stone([lx + 0.35, ly - next_offset], [0.30, 0.24]),
                                  Stone([lx + 0.70, ly], [0.30, 0.24])])


@pytest.mark.parametrize("next_offset", [0.09, 0.2])
def test_the_step_goes_to_the_next_stone_when_the_no_cross_over_cut_empties_it(feet, next_offset):
    """A right swing from the left foot; the next right stone is 9 cm to the right of the
    left foot, so its foothold (2 cm margin: 4.5-13.5 cm from the left foot) lies all within
    min_step_width (0.15 m) and the state machine's foothold regions keep only the stone the
    right foot came from, behind. The step goes to the next stone, at least stone_step_width
    (0.12 m) from the left foot, ahead of it -- not back. With the next stone 0.2 m to the
    right (its foothold not cut away) the step keeps min_step_width."""
    from m2v2.control.footsteps import no_cross_over_region
    ref = feet.reference[Side.LEFT, :2]
    stones = StoneRegions(_course_103_like(ref[0], ref[1], next_offset), margin=0.02)
    A = [no_cross_over_region(ref, 0.0, Side.RIGHT, 0.15, 1.0)]
    holds = allowable_on_stones(A, stones.footholds_near(ref[0], ref[1], 1.0, 0.0))
    calc = WalkingFootstepCalculator(0.001, WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.03),
                                     min_step_width=0.15, stones=stones)
    ctx = stepping_on_the_left(calc, feet)
    calc.GetInputPort("foothold_regions").FixValue(ctx, AbstractValue.Make(holds))
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.01)
    target = calc.GetOutputPort("step_target").Eval(sim.get_context())
    step_ref = target[:2] + reference_offset(target[2])
    planned = calc.GetOutputPort("planned_step").Eval(sim.get_context())[:2]
    next_hold = foothold(Stone([ref[0] + 0.35, ref[1] - next_offset], [0.30, 0.24]).polygon(), 0.0, 0.02)
    for p in (planned, step_ref):
        assert next_hold.buffer(1e-9).covers(Point(p))        # on the next stone
        assert p[0] > ref[0] + 0.2                              # ahead of the stance foot
        assert ref[1] - p[1] >= (0.15 if next_offset > 0.15 else 0.12) - 1e-9
