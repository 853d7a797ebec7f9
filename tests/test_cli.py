"""The command line: a short simulate run writes what it says; every run stores the scenario
it ran; bad input is one clear line with exit status 1, before any simulation."""

import os

import numpy as np
import pytest

from m2v2.analysis.signal_logs import SignalLogs
from m2v2.cli import main
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS


def test_simulate_writes_logs_plots_replay_and_the_scenario(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", str(DIAGRAMS / "stand.yaml"), "--duration", "0.3", "--out", str(out),
                 "--meshcat-html", "--set", "seed: 3"])
    text = capsys.readouterr().out
    assert code == 0
    assert "stayed up for the whole 0.30 s" in text
    assert "real-time factor" in text
    for name in ("scenario.yaml", "logs.npz", "overview.png", "torques.png", "replay.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        assert name in text
    logs = SignalLogs.load(out / "logs.npz")
    assert logs.t("com_true")[-1] > 0.29
    assert logs["applied_torque"].shape[1] == 12
    assert "<html" in (out / "replay.html").read_text()[:2000].lower()
    ran = load_scenario(out / "scenario.yaml")
    assert ran.duration == 0.3 and ran.seed == 3 and ran.name == "stand"


def test_the_stored_scenario_reproduces_the_run(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    assert main(["simulate", str(DIAGRAMS / "stand.yaml"), "--set", "duration: 0.2", "--out", str(first)]) == 0
    assert main(["simulate", str(first / "scenario.yaml"), "--out", str(second)]) == 0
    a, b = SignalLogs.load(first / "logs.npz"), SignalLogs.load(second / "logs.npz")
    assert sorted(a.data) == sorted(b.data)
    for name in a.data:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_a_fall_has_its_own_exit_status(tmp_path, capsys):
    code = main(["simulate", str(DIAGRAMS / "stand_pd.yaml"), "--out", str(tmp_path / "fall"),
                 "--set", "duration: 2.0",
                 "--set", "pushes: [{start: 0.3, duration: 0.1, impulse: 80, direction: [1, 0, 0]}]"])
    assert code == 3
    assert "FELL at t =" in capsys.readouterr().out
    assert (tmp_path / "fall" / "logs.npz").is_file()


@pytest.mark.parametrize("text,culprit", [
    ("duraton: 1.0\n", "duraton"),
    ("duration: [1\n", "YAML syntax error"),
    ("controller: !BalanceController {swing: {kp: [100, 300]}}\n", "controller.swing.kp"),
    ("controller: !Telepathy {}\n", "Telepathy"),
    ("robot: {plant: {contact_model: jelly}}\n", "robot.plant"),
    ("simulator: {integration_scheme: rk99}\n", "simulator"),
    ("seed: -1\n", "seed"),
    ("duration: !!python/object/apply:os.system ['true']\n", "python/object"),
    ("robot: {actuators: {bandwidth: soon}}\n", "robot.actuators.bandwidth"),
])
def test_bad_scenario_is_one_clear_line(tmp_path, capsys, text, culprit):
    bad = tmp_path / "typo.yaml"
    bad.write_text(text)
    assert main(["simulate", str(bad), "--out", str(tmp_path / "never")]) == 1
    captured = capsys.readouterr()
    assert "simulating" not in captured.out
    err = captured.err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    assert "typo.yaml" in err and culprit in err
    assert not (tmp_path / "never").exists()


def test_a_bad_override_is_one_clear_line(capsys):
    assert main(["simulate", str(DIAGRAMS / "stand.yaml"), "--set", "duration: soon"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "duration" in err and "soon" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_an_unwritable_output_folder_fails_before_the_run(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert main(["simulate", str(DIAGRAMS / "stand.yaml"), "--out", str(locked / "run")]) == 1
    captured = capsys.readouterr()
    assert "simulating" not in captured.out and "locked" in captured.err


def test_an_output_folder_that_is_a_file_fails_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["simulate", str(DIAGRAMS / "stand.yaml"), "--out", str(blocker / "run")]) == 1
    captured = capsys.readouterr()
    assert "simulating" not in captured.out and "output folder" in captured.err


def test_usage_errors_keep_argparse_status_2():
    with pytest.raises(SystemExit) as info:
        main(["simulate"])
    assert info.value.code == 2


def test_diagram_writes_graphviz_inside_the_output_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "evil.yaml"
    scenario.write_text((DIAGRAMS / "stand.yaml").read_text() + "\nname: ../../escape\n")
    assert main(["diagram", str(scenario)]) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.dot"))
    assert len(written) == 1 and written[0].parts[0] == "out"
    dot = (tmp_path / written[0]).read_text()
    for block in ("sea_actuators", "imu_estimator", "state_estimator", "controller", "push_disturbance"):
        assert block in dot
    out = capsys.readouterr().out
    assert "dot" in out



def test_plot_redraws_a_saved_run_without_simulating(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["simulate", str(DIAGRAMS / "stand.yaml"), "--set", "duration: 0.2", "--out", str(run)]) == 0
    (run / "overview.png").unlink()
    assert main(["plot", str(run / "logs.npz")]) == 0
    assert (run / "overview.png").stat().st_size > 0 and (run / "balance.png").is_file()
    assert main(["plot", str(run / "logs.npz"), "--signals", "icp,fz", "--out", str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / "signals.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["plot", str(run / "logs.npz"), "--signals", "icp,nonsense"]) == 1
    err = capsys.readouterr().err
    assert "nonsense" in err and err.count("\n") == 1
    (tmp_path / "junk.npz").write_text("not numpy")
    assert main(["plot", str(tmp_path / "junk.npz")]) == 1
