"""Signal logs: saved and read back unchanged."""

import numpy as np

from m2v2.analysis.signal_logs import SignalLogs


def test_signal_logs_round_trip(tmp_path):
    logs = SignalLogs(time={"a": np.arange(3.0)}, data={"a": np.ones((3, 2))})
    back = SignalLogs.load_npz(logs.save_npz(tmp_path / "x.npz"))
    assert np.array_equal(back["a"], logs["a"]) and np.array_equal(back.t("a"), logs.t("a"))
