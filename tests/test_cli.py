"""The command line: a short simulate run writes what it says; bad input is one clear line."""

import numpy as np

from m2v2.cli import main
from m2v2.analysis.signal_logs import SignalLogs

from conftest import DIAGRAMS


def test_simulate_writes_logs_plots_and_replay(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", str(DIAGRAMS / "stand.yaml"), "--duration", "0.3", "--out", str(out),
                 "--meshcat-html"])
    text = capsys.readouterr().out
    assert code == 0
    assert "stayed up for the whole 0.30 s" in text
    assert "real-time factor" in text
    for name in ("logs.npz", "overview.png", "torques.png", "replay.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        assert name in text
    logs = SignalLogs.load_npz(out / "logs.npz")
    assert logs.t("com_true")[-1] > 0.29
    assert logs["applied_torque"].shape[1] == 12
    assert "<html" in (out / "replay.html").read_text()[:2000].lower()


def test_bad_scenario_is_one_clear_line(tmp_path, capsys):
    bad = tmp_path / "typo.yaml"
    bad.write_text("duraton: 1.0\n")
    assert main(["simulate", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "typo.yaml" in err and "duraton" in err and "Traceback" not in err


def test_diagram_writes_graphviz(tmp_path):
    out = tmp_path / "stand.svg"
    assert main(["diagram", str(DIAGRAMS / "stand.yaml"), "--out", str(out)]) == 0
    dot = out.with_suffix(".dot").read_text()
    for block in ("sea_actuators", "imu_estimator", "state_estimator", "controller", "push_disturbance"):
        assert block in dot


def test_signal_logs_round_trip(tmp_path):
    logs = SignalLogs(time={"a": np.arange(3.0)}, data={"a": np.ones((3, 2))})
    back = SignalLogs.load_npz(logs.save_npz(tmp_path / "x.npz"))
    assert np.array_equal(back["a"], logs["a"]) and np.array_equal(back.t("a"), logs.t("a"))
