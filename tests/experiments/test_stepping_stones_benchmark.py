"""benchmarks/stepping_stones.py: a rerun into the same --out runs only what its results.csv
lacks, refuses a folder of other settings, and a run that did not finish is reported as not
run (exit status 1), not left out of the summary unsaid."""

import importlib.util
import json

import pytest

from conftest import ROOT

HEADER = ("seed,push,side,push_start,left_swing,right_swing,crossed,fell,fall_time,stones,stones_reached,touchdowns,"
          "overhang_max,overhangs,cpu_s\n")
ROW_100 = "100,0.0,,,7.856-8.584,8.824-9.538,1,0,,21,21,26,0.0000,0.000 0.020,165\n"


def _benchmark():
    path = ROOT / "benchmarks" / "stepping_stones.py"
    spec = importlib.util.spec_from_file_location("stepping_stones_benchmark", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _earlier_run(out, overrides=()):
    """An --out folder as a finished one-course run with the default ranges leaves it."""
    out.mkdir()
    (out / "results.csv").write_text(HEADER + ROW_100)
    (out / "settings.json").write_text(json.dumps(
        {"generator": {"groups": 7, "gap_max": 0.06, "group_gap_max": 0.08, "offset_max": 0.05},
         "push_time": 7.0, "push_phase": 0.45, "set": list(overrides)}))


def test_a_rerun_runs_only_what_is_missing_and_refuses_other_settings(tmp_path, capsys):
    out = tmp_path / "out"
    _earlier_run(out)
    bench = _benchmark()
    bench.main(["--seeds", "1", "--push-seeds", "0", "--workers", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert "1 runs already in" in text and "running the other 0" in text
    assert "crossed             1/1" in text and "over 2 touchdowns" in text and "max 2.0 %" in text
    with pytest.raises(SystemExit, match="other course ranges"):
        bench.main(["--seeds", "1", "--push-seeds", "0", "--gap-max", "0.07", "--out", str(out)])


def test_a_run_that_did_not_finish_is_reported_and_fails_the_benchmark(tmp_path, capsys):
    """Seed 101's run raises in its worker (an override naming no scenario key), as a run whose
    process dies does: the summary counts the one course that ran, names the one that did not,
    and the benchmark exits 1."""
    bad = "no_such_key: 1"
    out = tmp_path / "out"
    _earlier_run(out, [bad])
    with pytest.raises(SystemExit) as e:
        _benchmark().main(["--seeds", "2", "--push-seeds", "0", "--workers", "1", "--set", bad, "--out", str(out)])
    assert e.value.code == 1
    text = capsys.readouterr().out
    assert "crossed             1/1" in text
    assert "NOT RUN             1 of 2 runs did not finish (seed=101 push=0.0 " in text


def test_the_pushes_are_timed_off_the_unpushed_runs_swings(tmp_path, capsys):
    """push_start puts the push at its phase of a swing; swing_windows reads each leg's first
    mid swing after the given time off the logs; a pushed run whose swing the unpushed run
    lacks is reported as not run, and the benchmark exits 1."""
    import numpy as np

    from m2v2.control.gait import ControllerState as C
    bench = _benchmark()
    assert bench.push_start("7.856-8.584", 0.45) == pytest.approx(7.856 + 0.45 * 0.728)
    assert bench.push_start("", 0.45) is None

    class Logs(dict):
        def t(self, name):
            return np.arange(len(self[name])) * 0.5
    states = [C.RIGHT_MID_STANCE_LEFT_MID_SWING, C.RIGHT_MID_STANCE_LEFT_MID_SWING, C.LEFT_LOADING_RIGHT_PRE_SWING,
              C.LEFT_MID_STANCE_RIGHT_MID_SWING, C.LEFT_MID_STANCE_RIGHT_MID_SWING, C.LEFT_MID_STANCE_RIGHT_MID_SWING,
              C.RIGHT_LOADING_LEFT_PRE_SWING, C.RIGHT_MID_STANCE_LEFT_MID_SWING, C.RIGHT_LOADING_LEFT_PRE_SWING]
    logs = Logs(controller_state=np.array([[float(s)] for s in states]))
    assert bench.swing_windows(logs, 0.2) == {"left": "3.500-4.000", "right": "1.500-3.000"}
    assert bench.swing_windows(logs, 3.6) == {}
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text(HEADER + "100,0.0,,,,,1,0,,21,21,26,0.0000,0.000 0.020,165\n")
    (out / "settings.json").write_text(json.dumps(
        {"generator": {"groups": 7, "gap_max": 0.06, "group_gap_max": 0.08, "offset_max": 0.05},
         "push_time": 7.0, "push_phase": 0.45, "set": []}))
    with pytest.raises(SystemExit) as e:
        bench.main(["--seeds", "1", "--push-seeds", "1", "--workers", "1", "--out", str(out)])
    assert e.value.code == 1
    text = capsys.readouterr().out
    assert "seed=100 outward: no left swing after 7 s" in text and "seed=100 inward: no right swing after 7 s" in text
    assert "NOT RUN             2 of 3 runs did not finish" in text
