"""benchmarks/monte_carlo.py: --spec picks the spec, the report counts falls before the push
apart, and a phased (walking) envelope is not replaced by a direction-only envelope.csv."""

import importlib.util

import pytest

from conftest import DIAGRAMS, ROOT


def _benchmark():
    spec = importlib.util.spec_from_file_location("monte_carlo_benchmark", ROOT / "benchmarks" / "monte_carlo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TINY = """\
name: tiny_mc
base: {base}
overrides: ["duration: 0.6"]
cases:
  - {{push.impulse: 5, push.start: 0.1}}
  - {{push.impulse: 100, push.start: 0.1}}
"""


def test_spec_option_runs_that_spec_and_reports_its_failure(tmp_path, capsys):
    spec = tmp_path / "tiny_mc.yaml"
    spec.write_text(TINY.format(base=DIAGRAMS / "stand_pd.yaml"))
    out = tmp_path / "out"
    _benchmark().main(["--spec", str(spec), "--workers", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert "recovered 1 of 2 = 50.0%" in text
    assert "of which fell before the push: 0" in text      # the 100 N s push at 0.1 s toppled it
    failures = (out / "failures.csv").read_text().splitlines()
    assert len(failures) == 2 and failures[1].startswith("1,fell,")
    assert (out / "success_direction_impulse.png").stat().st_size > 0


def test_a_phased_envelope_is_not_replaced_by_a_direction_only_one(tmp_path):
    csv = tmp_path / "envelope.csv"
    csv.write_text("direction_deg,duration,recovered,fell,resolution\n0,0.1,25,27.5,2.5\n")
    with pytest.raises(SystemExit, match="depends on the swing phase"):
        _benchmark().main(["--task", "walk", "--envelope", str(csv)])
