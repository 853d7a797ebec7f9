"""Sweeps end to end: a tiny spec (one case stands, one is pushed and stands, one falls, one
raises) on 2 local spawn processes and on a Dask LocalCluster; reruns skip finished cases."""

import json
import pathlib
import types

import numpy as np
import pytest

from m2v2.cli import main
from m2v2.experiments.sweep import (
    Case,
    SpecError,
    interpolate_envelope,
    load_spec,
    make_cases,
    read_table,
    run_case,
    run_cases,
    run_sweep,
    spec_from_dict,
)

from conftest import DIAGRAMS

TINY = """\
name: tiny
base: {base}
overrides: ["duration: 0.6"]
cases:
  - {{}}
  - {{push.impulse: 5, push.start: 0.1}}
  - {{push.impulse: 100, push.start: 0.1}}
  - {{robot.model: {broken}}}
"""


@pytest.fixture
def tiny(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='m2v2'><link name='pelvis'>")   # exists, does not parse
    spec = tmp_path / "tiny.yaml"
    spec.write_text(TINY.format(base=DIAGRAMS / "stand_pd.yaml", broken=broken))
    return spec


def _check_table(table):
    assert list(table["case"].astype(str)) == ["0", "1", "2", "3"]
    assert list(table["outcome"]) == ["stood", "stood", "fell", "error"]
    assert list(table["recovered"]) == [True, True, False, False]
    assert np.isnan(table["fall_time"][0]) and 0.1 < table["fall_time"][2] < 0.6
    assert "XML" in table["error"][3]
    assert (table["wall_time"] > 0).all()
    assert {"push.impulse", "push.start", "robot.model", "scenario", "overrides"} <= set(table.columns)


def test_two_local_workers_then_a_rerun_that_skips_every_finished_case(tiny, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(tiny), "--workers", "2", "--out", str(out), "--no-progress",
                 "--map", "push_start,push_impulse"]) == 6  # one raised
    assert (out / "success_push_start_push_impulse.png").stat().st_size > 0
    table = read_table(out / "results.csv")
    _check_table(table)
    # Cases that did not stay up keep what it takes to look at them again.
    assert {p.name for p in (out / "cases" / "2").iterdir()} == {"scenario.yaml", "logs.npz"}
    assert "Traceback" in (out / "cases" / "3" / "error.txt").read_text()
    # Each row carries the exact scenario it ran.
    from m2v2.experiments.scenario import load_scenario
    assert load_scenario(data=table["scenario"][2]).pushes[0].impulse == 100
    # A rerun finds everything done; a changed case alone runs again.
    again = run_sweep(tiny, out_dir=out, workers=2, progress=False)
    assert (again.ran, again.skipped) == (0, 4)
    tiny.write_text(tiny.read_text().replace("push.impulse: 5,", "push.impulse: 6,"))
    changed = run_sweep(tiny, out_dir=out, workers=2, progress=False)
    assert (changed.ran, changed.skipped) == (1, 3)
    assert len(changed.table) == 4 and changed.table["push.impulse"][1] == 6
    assert len((out / "cases.jsonl").read_text().splitlines()) == 5


def test_a_dask_local_cluster_runs_the_same_sweep(tiny, tmp_path):
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        result = run_sweep(tiny, out_dir=tmp_path / "dask", dask=client, progress=False)
    _check_table(result.table)
    assert result.ran == 4


def test_grid_and_random_cases_and_their_overrides():
    spec = spec_from_dict({"base": str(DIAGRAMS / "balance_push.yaml"), "settle": 2.0,
                           "grid": {"push.impulse": [10, 20], "push.direction_deg": [0, -90]}})
    cases = make_cases(spec)
    assert [c.case_id for c in cases] == ["0", "1", "2", "3"]
    from m2v2.experiments.scenario import load_scenario
    s = load_scenario(data=cases[3].scenario)
    assert s.pushes[0].impulse == 20 and np.allclose(s.pushes[0].direction, [0, -1, 0], atol=1e-12)
    assert s.duration == pytest.approx(3.5 + 0.1 + 2.0)
    assert s.controller.balance.balance_side == "left"        # the base's controller kept
    random = {"base": str(DIAGRAMS / "balance_push.yaml"), "phase_clock": {"start": 0.5, "period": 3.0},
              "random": {"cases": 3, "seed": 4, "draws": {"push.phase": {"uniform": [0, 1]},
                                                          "robot.ground.friction": {"uniform": [0.6, 1.0]},
                                                          "robot.model_error.seed": {"integers": [0, 100]}}}}
    a = make_cases(spec_from_dict(random))
    random["random"]["cases"] = 12
    b = make_cases(spec_from_dict(random))
    # More draws keep the earlier cases, ids included (past ten cases too: a rerun with a larger
    # count skips what it finished).
    assert [(c.case_id, c.key) for c in a] == [(c.case_id, c.key) for c in b[:3]]
    for c in a:
        s = load_scenario(data=c.scenario)
        assert 0.5 <= s.pushes[0].start <= 3.5 and 0.6 <= s.robot.ground.friction <= 1.0


def test_envelope_interpolation_is_linear_and_periodic():
    assert interpolate_envelope([0, -90], [26, 30], -45) == pytest.approx(28)
    assert interpolate_envelope([0, 90, 180, 270], [1, 2, 3, 4], 315) == pytest.approx(2.5)
    assert interpolate_envelope([10], [7], 200) == 7


@pytest.mark.parametrize("text, message", [
    ("cases: [{{}}]", "base: expected the base scenario file"),
    ("base: {base}\ngrid: {{push.force: [1]}}", "grid.push.force: unknown push knob 'force'"),
    ("base: {base}\ngrid: {{robot.ground.friction: [0.5]}}\ncases: [{{}}]", "exactly one of grid, random, cases"),
    ("base: {base}\nrandom: {{cases: 2, seed: 0, draws: {{seed: {{normal: [0, 1]}}}}}}", "random.draws.seed: expected"),
    ("base: {base}\ngrid: {{robot.ground.frixion: [0.5]}}", r"case 0 \(robot.ground.frixion=0.5\): .*frixion"),
    ("base: {base}\ngrid: {{push.phase: [0.5]}}", "push.phase needs the spec's phase_clock"),
])
def test_a_bad_spec_is_one_line_naming_the_file_and_key(tmp_path, capsys, text, message):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text.format(base=DIAGRAMS / "stand_pd.yaml"))
    with pytest.raises(SpecError, match=message):
        make_cases(load_spec(spec))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {spec}: ") and "\n" not in err


def test_a_table_that_cannot_be_written_fails_before_any_run(tiny, tmp_path, capsys):
    assert main(["sweep", str(tiny), "--out", str(tmp_path / "t"), "--table", "results.txt"]) == 1
    assert "table: expected a file name ending in .csv or .parquet" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
    assert main(["sweep", str(tiny), "--workers", "0"]) == 1
    assert capsys.readouterr().err.startswith("error: --workers: expected a positive number")


def test_the_journal_survives_a_torn_last_line(tiny, tmp_path):
    from m2v2.experiments.sweep import read_journal
    out = tmp_path / "j"
    out.mkdir()
    (out / "cases.jsonl").write_text(json.dumps({"case": "0", "key": "k", "outcome": "stood"}) + "\n{\"case\": ")
    assert list(read_journal(out)) == ["0"]


def test_bisection_narrows_to_the_edge_of_a_monotonic_outcome():
    from m2v2.experiments.envelope import Search, envelope_rows, success_rate_grid
    s = Search("fwd", 0.0, 0.1, high=40.0)
    for _ in range(6):
        j = s.next_impulse()
        s.record(j, recovered=j <= 26.2)
    (row,) = envelope_rows([s])
    assert row["recovered"] <= 26.2 < row["fell"] and row["resolution"] == pytest.approx(40 / 32)
    never = Search("weak", 0.0, 0.1, high=10.0)
    never.record(10.0, recovered=True)
    assert never.unbounded and envelope_rows([never])[0]["recovered"] == float("inf")
    rate, count = success_rate_grid(np.array([0.5, 0.5, 1.5]), np.array([0.5, 0.5, 0.5]),
                                    np.array([True, False, True]), np.array([0, 1, 2]), np.array([0, 1]))
    assert rate.tolist() == [[0.5, 1.0]] and count.tolist() == [[2, 1]]


def test_a_case_past_its_wall_time_budget_is_a_timed_out_row_with_logs_and_is_retried(tmp_path):
    from m2v2.experiments.scenario import dump_scenario, load_scenario
    scenario = dump_scenario(load_scenario(DIAGRAMS / "stand_pd.yaml", data=["duration: 30.0"]))
    output = run_case(Case("0", {}, [], scenario, timeout=0.5))
    row = output.row
    assert row["outcome"] == "timed_out" and not row["recovered"]
    assert 0.0 < row["end_time"] < 30.0 and row["wall_time"] < 20.0
    assert "logs.npz" in output.files and "scenario.yaml" in output.files
    # A finished timed_out case is skipped by a rerun unless errors are retried.
    out = tmp_path / "t"
    out.mkdir()
    (out / "cases.jsonl").write_text(json.dumps(row) + "\n")
    short = Case("0", {}, [], scenario, key=row["key"], timeout=0.5)
    assert run_cases([short], out, workers=1, progress=False).ran == 0
    again = run_cases([short], out, workers=1, progress=False, retry_errors=True)
    assert again.ran == 1 and list(again.table["outcome"]) == ["timed_out"]


def test_a_bad_timeout_is_one_line(tiny, tmp_path, capsys):
    assert main(["sweep", str(tiny), "--out", str(tmp_path / "o"), "--timeout", "-1"]) == 1
    assert capsys.readouterr().err.strip() == "error: timeout: expected a positive number of seconds, got -1.0"
    tiny.write_text(tiny.read_text() + "timeout: 0\n")
    with pytest.raises(SpecError, match="timeout"):
        load_spec(tiny)


def test_an_envelope_with_a_phase_axis_is_linear_in_angle_then_in_phase_and_held_beyond():
    from m2v2.experiments.sweep import envelope_at
    env = {"direction_deg": [0, 90, 180, -90], "phase": [0.2, 0.45, 0.7],
           "impulse": [[5, 5, 5], [4, 17, 11], [10, 10, 10], [5, 4, 7]]}
    assert envelope_at(env, 90, 0.45) == pytest.approx(17)
    assert envelope_at(env, 45, 0.45) == pytest.approx(11)           # halfway between 5 and 17
    assert envelope_at(env, 90, 0.575) == pytest.approx(14)          # halfway between 17 and 11
    assert envelope_at(env, 90, 0.0) == envelope_at(env, 90, 0.2) == pytest.approx(4)   # held
    assert envelope_at(env, -135, 1.0) == pytest.approx(8.5)         # (7 + 10) / 2, held at 0.7
    assert envelope_at({"direction_deg": [0, -90], "impulse": [26, 30]}, -45) == pytest.approx(28)
    with pytest.raises(ValueError, match="push.phase"):
        envelope_at(env, 0)


@pytest.mark.parametrize("envelope, message", [
    ("{direction_deg: [0, 90], phase: [0.2, 0.5], impulse: [1, 2]}", r"envelope.impulse\[0\]: expected 2 numbers"),
    ("{direction_deg: [0, 90], phase: [0.2], impulse: [[1]]}", "envelope.impulse: expected 2 rows"),
])
def test_a_bad_phased_envelope_names_its_field(tmp_path, envelope, message):
    spec = tmp_path / "bad.yaml"
    spec.write_text(f"base: {DIAGRAMS / 'walk.yaml'}\nphase_clock: {{start: 4, period: 0.7}}\n"
                    f"envelope: {envelope}\nrandom: {{cases: 2, seed: 0, draws: "
                    f"{{push.phase: {{uniform: [0, 1]}}, push.envelope_fraction: {{uniform: [0, 0.9]}}}}}}")
    with pytest.raises(SpecError, match=message):
        load_spec(spec)
    spec.write_text(f"base: {DIAGRAMS / 'walk.yaml'}\nenvelope: {{direction_deg: [0], phase: [0.2], impulse: [[1]]}}\n"
                    "grid: {push.envelope_fraction: [0.5]}")
    with pytest.raises(SpecError, match="phase axis needs push.phase"):
        load_spec(spec)


def test_the_walking_monte_carlo_spec_pushes_in_the_left_swing_within_its_envelope():
    """sweeps/monte_carlo_walk.yaml makes cases of walk.yaml (its estimator in the loop), each
    one 0.05 s push inside the clocked left swing at up to 90 % of the envelope there, the run
    3 s past it, and a random robot, friction and noise seed; no simulation."""
    import yaml

    from m2v2.experiments.scenario import load_scenario
    from m2v2.experiments.sweep import envelope_at

    from conftest import ROOT
    data = yaml.safe_load((ROOT / "sweeps" / "monte_carlo_walk.yaml").read_text())
    data["random"]["cases"] = 8
    spec = spec_from_dict(data, ROOT / "sweeps", "monte_carlo_walk.yaml")
    walk = load_scenario(DIAGRAMS / "walk.yaml")
    clock = spec.phase_clock
    seeds = set()
    for case in make_cases(spec):
        s = load_scenario(data=case.scenario)
        (p,) = s.pushes
        v = case.values
        assert p.duration == 0.05 and clock["start"] <= p.start <= clock["start"] + clock["period"]
        angle = np.degrees(np.arctan2(p.direction[1], p.direction[0]))
        assert angle == pytest.approx(v["push.direction_deg"])
        assert 0 <= p.impulse <= 0.9 * envelope_at(spec.envelope, angle, v["push.phase"]) + 1e-9
        assert s.duration == pytest.approx(p.start + 0.05 + 3.0)
        assert s.estimator == walk.estimator and not s.estimator.use_ground_truth_state
        assert type(s.controller).__name__ == "WalkingController"
        assert s.robot.model_error.mass_error == 0.1 and s.robot.model_error.inertia_error == 0.1
        assert 0.6 <= s.robot.ground.friction <= 1.0
        seeds.add((s.seed, s.robot.model_error.seed))
    assert len(seeds) == 8


def test_the_pushed_walk_seed_spec_is_the_papers_run_on_twenty_noise_seeds():
    """sweeps/walk_push_seeds.yaml: walk_push.yaml as it ships (the estimator in the loop, its
    three pushes, 17 s), one case per noise seed 0-19 and nothing else changed; no simulation."""
    import yaml

    from m2v2.experiments.scenario import dump_scenario, load_scenario

    from conftest import ROOT
    data = yaml.safe_load((ROOT / "sweeps" / "walk_push_seeds.yaml").read_text())
    spec = spec_from_dict(data, ROOT / "sweeps", "walk_push_seeds.yaml")
    paper = load_scenario(DIAGRAMS / "walk_push.yaml")
    cases = list(make_cases(spec))
    assert [load_scenario(data=c.scenario).seed for c in cases] == list(range(20))
    for case in cases:
        s = load_scenario(data=case.scenario)
        assert not s.estimator.use_ground_truth_state and len(s.pushes) == 3
        s.seed = paper.seed
        assert dump_scenario(s) == dump_scenario(paper)


def test_the_all_round_balancing_spec_is_the_balancing_one_over_the_whole_circle():
    """sweeps/monte_carlo_balance_all_round.yaml: case i is monte_carlo_balance.yaml's case i
    (fraction, start, seeds, friction) but for its direction, drawn over 360 deg, and its
    impulse is up to 90 % of the all-round envelope there; no simulation."""
    import yaml

    from m2v2.experiments.scenario import load_scenario

    from conftest import ROOT
    specs = []
    for name in ("monte_carlo_balance_all_round", "monte_carlo_balance"):
        data = yaml.safe_load((ROOT / "sweeps" / f"{name}.yaml").read_text())
        data["random"]["cases"] = 12
        specs.append(spec_from_dict(data, ROOT / "sweeps", f"{name}.yaml"))
    everywhere, measured_span = specs
    assert len(everywhere.envelope["direction_deg"]) == 12
    angles = []
    for case, old in zip(make_cases(everywhere), make_cases(measured_span), strict=True):
        s = load_scenario(data=case.scenario)
        p = s.pushes[0]
        angle = float(np.degrees(np.arctan2(p.direction[1], p.direction[0])))
        env = interpolate_envelope(everywhere.envelope["direction_deg"], everywhere.envelope["impulse"], angle)
        assert p.impulse == pytest.approx(case.values["push.envelope_fraction"] * env)
        assert p.impulse <= 0.9 * env + 1e-9
        assert {k: v for k, v in case.values.items() if k != "push.direction_deg"} == \
            {k: v for k, v in old.values.items() if k != "push.direction_deg"}
        angles.append(angle)
    assert min(angles) < -90 and max(angles) > 0      # beyond the old span on both sides


def test_probes_below_an_edge_run_only_impulses_under_it_and_report_the_falls(monkeypatch, tmp_path):
    """probe_below runs each probe under a search's largest recovered impulse (not at or
    above it, nor one the bisection ran) and lists, per search, the ones that fell: here a
    hole at 8 N s below an edge of 27, none below an edge of 10 (12 and 20 are above it, 8
    was one of its bisection's steps)."""
    import pandas as pd

    from m2v2.experiments import envelope
    from m2v2.experiments.envelope import Search, probe_below
    holed, whole = Search("out", 90.0, 0.05, high=32.0), Search("in", -90.0, 0.05, high=32.0)
    for search, edge in ((holed, 27.2), (whole, 10.2)):   # bisected: 32, 16, 8, ... tried and not probed again
        for _ in range(6):
            j = search.next_impulse()
            search.record(j, recovered=j <= edge)
    assert holed.lo == 27.0 and whole.lo == 10.0 and 8.0 in whole.tried
    ran = []

    def fake_run(cases, out_dir, **kwargs):
        ran.extend((c.values["push.direction_deg"], c.values["push.impulse"]) for c in cases)
        recovered = [not (c.values["push.direction_deg"] == 90.0 and c.values["push.impulse"] == 8.0) for c in cases]
        return types.SimpleNamespace(table=pd.DataFrame({"case": [c.case_id for c in cases], "recovered": recovered}))

    monkeypatch.setattr(envelope, "run_cases", fake_run)
    monkeypatch.setattr(envelope, "open_pool", lambda workers, dask: types.SimpleNamespace(close=lambda: None))
    base = pathlib.Path(__file__).resolve().parents[2] / "diagrams" / "walk_push.yaml"
    fell = probe_below(base, [holed, whole], [12.0, 8.0, 20.0], tmp_path)
    assert fell == [[8.0], []]
    assert sorted(ran) == [(90.0, 8.0), (90.0, 12.0), (90.0, 20.0)]
