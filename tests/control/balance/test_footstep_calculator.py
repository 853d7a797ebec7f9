"""The balancing footstep calculator's numerics (Sec. 4.3.1, Eq. 1)."""

import numpy as np
import pytest

from m2v2.control.balance.footstep_calculator import balancing_step


def test_eq1_step_toward_the_icp():
    """Ankle at (0, 0.1), ICP at (0.3, 0.5): the step is 0.3 m along (0.6, 0.8)."""
    assert balancing_step(np.array([0.0, 0.1]), np.array([0.3, 0.5]), 0.3) == pytest.approx([0.18, 0.34])
    with pytest.raises(ValueError):
        balancing_step(np.zeros(2), np.zeros(2), 0.3)
