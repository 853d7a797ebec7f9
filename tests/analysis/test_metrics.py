"""m2v2.analysis.metrics on hand-made logs."""

import numpy as np

from m2v2.analysis.metrics import first_state_window
from m2v2.control.gait import ControllerState as C


class _Logs(dict):
    """SignalLogs' two reads that first_state_window makes, on a 0.5 s sample period."""

    def t(self, name):
        return np.arange(len(self[name])) * 0.5


def test_first_state_window_is_the_first_stretch_begun_after_the_time():
    """States sampled at 0, 0.5, 1.0, ... s: a left swing at 0-0.5 (begun before any time
    asked about, so never the answer), a right swing at 1.5-2.5 left at 3.0, a left swing
    from 3.5 left at 4.0, and one from 5.0 never left (its end is the log's last time)."""
    L, R = C.RIGHT_MID_STANCE_LEFT_MID_SWING, C.LEFT_MID_STANCE_RIGHT_MID_SWING
    states = [L, L, C.LEFT_LOADING_RIGHT_PRE_SWING, R, R, R, C.RIGHT_LOADING_LEFT_PRE_SWING, L,
              C.RIGHT_LOADING_LEFT_PRE_SWING, C.RIGHT_LOADING_LEFT_PRE_SWING, L, L]
    logs = _Logs(controller_state=np.array([[float(s)] for s in states]))
    assert first_state_window(logs, R, 0.2) == (1.5, 3.0)
    assert first_state_window(logs, L, 0.2) == (3.5, 4.0)
    assert first_state_window(logs, L, 3.5) == (5.0, 5.5)
    assert first_state_window(logs, R, 1.5) is None      # begun at 1.5, not after it
    assert first_state_window(logs, C.STOP_IN_DOUBLE_SUPPORT, 0.0) is None
