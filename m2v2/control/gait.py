"""The gait's vocabulary, shared by every task's state machine and sub-controller (Sec. 4.1,
Fig. 3): the controller states, what the swing leg is doing, and the states by side."""

import enum

import numpy as np

from m2v2.model import Side


class ControllerState(enum.IntEnum):
    """Controller state s (Fig. 3). Walking states are named '<stance side> <stance phase>,
    <swing side> <swing phase>'."""

    STOP_IN_DOUBLE_SUPPORT = 0
    TRANSFER_TO_LEFT = 1
    TRANSFER_TO_RIGHT = 2
    LEFT_LOADING_RIGHT_PRE_SWING = 3
    LEFT_MID_STANCE_RIGHT_MID_SWING = 4
    LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING = 5
    RIGHT_LOADING_LEFT_PRE_SWING = 6
    RIGHT_MID_STANCE_LEFT_MID_SWING = 7
    RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING = 8

    @property
    def support_side(self) -> Side | None:
        """The single-support, loading or transfer side; None when stopped."""
        if self in (ControllerState.TRANSFER_TO_LEFT, ControllerState.LEFT_LOADING_RIGHT_PRE_SWING,
                    ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING,
                    ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING):
            return Side.LEFT
        if self == ControllerState.STOP_IN_DOUBLE_SUPPORT:
            return None
        return Side.RIGHT

    @property
    def single_support(self) -> bool:
        """Whether only the support side's foot is loaded (mid and terminal stance)."""
        return self in (ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING,
                        ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
                        ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING,
                        ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING)

    def legs_in_stance(self) -> np.ndarray:
        """(2,) 1.0 for each leg in stance (left, right)."""
        if not self.single_support:
            return np.ones(2)
        out = np.zeros(2)
        out[self.support_side] = 1.0
        return out


class SwingMode(enum.IntEnum):
    """What the swing leg is doing (the state machine's `swing_mode` output)."""

    NONE = 0       # double support
    HOLD = 1       # lifted and held (one-leg balance)
    STEP = 2       # mid swing: tracking toward the step target
    TERMINAL = 3   # terminal swing: trajectory done, soft ankle, waiting for touchdown
    PRE_SWING = 4  # pre-swing (walking): constant hip torque only, the foot still down


def single_support_state(side: Side) -> ControllerState:
    """The mid-stance state with `side` in stance."""
    return (ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING if side == Side.LEFT
            else ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING)


def terminal_state(side: Side) -> ControllerState:
    """The terminal-stance / terminal-swing state with `side` in stance."""
    return (ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING if side == Side.LEFT
            else ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING)


def transfer_state(side: Side) -> ControllerState:
    """Transfer-to-`side`."""
    return ControllerState.TRANSFER_TO_LEFT if side == Side.LEFT else ControllerState.TRANSFER_TO_RIGHT
