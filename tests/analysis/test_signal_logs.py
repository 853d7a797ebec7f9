"""Signal logs: saved and read back unchanged."""

import numpy as np

from m2v2.analysis.signal_logs import SignalLogs


def test_signal_logs_round_trip(tmp_path):
    logs = SignalLogs(time={"a": np.arange(3.0)}, data={"a": np.ones((3, 2))})
    back = SignalLogs.load(logs.save_npz(tmp_path / "x.npz"))
    assert np.array_equal(back["a"], logs["a"]) and np.array_equal(back.t("a"), logs.t("a"))


def test_loading_something_else_names_the_file(tmp_path):
    import pytest
    (tmp_path / "a.npz").write_text("text")
    with pytest.raises(ValueError, match="a.npz"):
        SignalLogs.load(tmp_path / "a.npz")
    with pytest.raises(ValueError, match="no logs file"):
        SignalLogs.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "b.npz", x=np.ones(3))
    with pytest.raises(ValueError, match="sample times"):
        SignalLogs.load(tmp_path / "b.npz")
