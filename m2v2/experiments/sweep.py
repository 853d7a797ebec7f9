"""Sweeps: hundreds of scenario runs from one spec, in parallel processes, into one table.

A spec (YAML) names a base scenario and varies it: a grid, random draws with a seed, or an
explicit list of cases. Each case is a list of YAML override texts on the base, resolved in
the parent into the full scenario text (`dump_scenario`): that text is all a worker needs (it
pickles, runs anywhere m2v2 is installed) and is stored beside the case's result.

Parallelism is processes -- Drake's MonteCarloSimulation cannot run Python systems in
parallel (Drake issue 15537) -- on a local spawn-context pool by default, or on an existing
Dask distributed cluster given its scheduler address (or a Client). No scheduler of our own.

Every finished case is appended to `cases.jsonl` in the output folder as it arrives (a
killed sweep loses nothing it finished); the table (CSV or Parquet, one row per case) is
rewritten from that journal. A rerun skips cases whose id and scenario text are already in
the journal (case i keeps its id however many cases the spec has). A case whose simulation
raises is an `error` row with its traceback; a case that runs past the spec's `timeout` (wall
seconds) is stopped there and is a `timed_out` row with its logs; a case that did not stay up
keeps its scenario.yaml and logs.npz (re-plot with `m2v2 plot`).

Spec format (paths relative to the spec file):

    name: balance_grid
    base: ../diagrams/balance_push.yaml
    overrides: ["robot: {sensors: {enabled: true}}"]   # on every case (optional)
    settle: 2.0          # optional: each case runs until push end + settle [s]
    timeout: 600         # optional: a case stops after this much wall time [s] (timed_out)
    grid:                # or random: {cases: N, seed: S, draws: {...}}, or cases: [{...}, ...]
      push.impulse: [10, 20, 30]
      push.direction_deg: [0, -90]

Variables: `push.impulse` [N s], `push.direction_deg` [deg] (in the ground plane, 0 forward
(+x), 90 to the robot's left (+y)), `push.start` [s], `push.duration` [s], `push.phase`
(start = phase_clock.start + phase * phase_clock.period, e.g. within one-leg balance or a
gait cycle), `push.envelope_fraction` (impulse = fraction * the spec's `envelope` at that
direction, linear in angle, periodic; with the envelope's optional `phase: [...]` axis its
`impulse` is one row per direction, one column per phase, and the case's push.phase picks
the column, linear between the measured phases and held beyond them -- a walking envelope
is measured at a few phases of a swing and differs between them several-fold); and any
scenario field by its YAML path, e.g.
`robot.ground.friction`, `robot.actuators.bandwidth`, `robot.sensors.imu.gyro_bias`,
`robot.model_error.mass_error`, `robot.model_error.seed`, `seed` (sensor noise),
`controller.balance.balance_side`. A variable's push knobs edit the base scenario's first
push (its other fields kept). Random draws: `{uniform: [lo, hi]}` (lo, hi numbers or equal-
length lists), `{integers: [lo, hi]}` (hi excluded), `{choice: [a, b, ...]}`; case i draws
from a generator seeded by (seed, i), so growing `cases` keeps the earlier cases as they were.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import pathlib
import tempfile
import time
import traceback
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import yaml

#: Outcome names in the table (m2v2.experiments.runner.Outcome, lower case) and `error`.
ERROR = "error"
TIMED_OUT = "timed_out"
#: The outcomes --retry-errors runs again: they say nothing about the robot.
RETRIED = (ERROR, TIMED_OUT)
_PUSH_KNOBS = ("impulse", "direction_deg", "start", "duration", "phase", "envelope_fraction")
_DISTRIBUTIONS = ("uniform", "integers", "choice")


class SpecError(ValueError):
    """A sweep spec is wrong; the message names the file and the key's YAML path."""


# ---------------------------------------------------------------------------------------------
# Numerics: distributions, the envelope interpolation, push overrides.

def draw(dist: dict, rng: np.random.Generator):
    """One value of a distribution {uniform: [lo, hi]} | {integers: [lo, hi]} | {choice: [...]}
    (validated by SweepSpec.validate); vectors come back as lists, numbers as Python floats."""
    (kind, arg), = dist.items()
    if kind == "uniform":
        lo, hi = np.asarray(arg[0], dtype=float), np.asarray(arg[1], dtype=float)
        v = np.asarray(rng.uniform(lo, hi))
        return v.tolist() if v.ndim else float(v)
    if kind == "integers":
        return int(rng.integers(arg[0], arg[1]))
    return arg[int(rng.integers(len(arg)))]


def interpolate_envelope(direction_deg: Sequence[float], impulse: Sequence[float], angle_deg: float) -> float:
    """The envelope [N s] at `angle_deg`, linear in angle between the measured directions and
    periodic over 360 deg (one measured direction: that value everywhere)."""
    a = np.mod(np.asarray(direction_deg, dtype=float), 360.0)
    order = np.argsort(a)
    a, j = a[order], np.asarray(impulse, dtype=float)[order]
    return float(np.interp(np.mod(angle_deg, 360.0), np.r_[a[-1] - 360.0, a, a[0] + 360.0], np.r_[j[-1], j, j[0]]))


def envelope_at(envelope: dict, angle_deg: float, phase: float | None = None) -> float:
    """The spec's envelope [N s] at `angle_deg` and, for an envelope with a `phase` axis (its
    impulse a row per direction, a column per phase), at `phase`: periodic-linear in angle at
    each measured phase, then linear in phase between them, held constant beyond the first
    and last (np.interp's ends: no figure outside what was measured is made up)."""
    if "phase" not in envelope:
        return interpolate_envelope(envelope["direction_deg"], envelope["impulse"], angle_deg)
    if phase is None:
        raise ValueError("an envelope with a phase axis needs the case's push.phase")
    rows = np.asarray(envelope["impulse"], dtype=float)
    at_angle = [interpolate_envelope(envelope["direction_deg"], rows[:, k], angle_deg) for k in range(rows.shape[1])]
    phases = np.asarray(envelope["phase"], dtype=float)
    order = np.argsort(phases)
    return float(np.interp(phase, phases[order], np.asarray(at_angle)[order]))


def push_override(base_push, knobs: dict, spec: SweepSpec) -> tuple[str, float]:
    """The `pushes:` override text for the base scenario's first push edited by the push
    knobs, and the push's end time [s]."""
    duration = float(knobs.get("duration", base_push.duration))
    impulse = float(base_push.impulse) if base_push.impulse > 0 else float(np.linalg.norm(base_push.force)) * duration
    if base_push.impulse > 0 or not any(base_push.force):
        d = np.asarray(base_push.direction, dtype=float)
    else:
        d = np.asarray(base_push.force, dtype=float)
    angle = math.degrees(math.atan2(d[1], d[0]))
    angle = float(knobs.get("direction_deg", angle))
    start = float(knobs.get("start", base_push.start))
    if "phase" in knobs:
        start = spec.phase_clock["start"] + float(knobs["phase"]) * spec.phase_clock["period"]
    if "envelope_fraction" in knobs:
        phase = float(knobs["phase"]) if "phase" in knobs else None
        impulse = float(knobs["envelope_fraction"]) * envelope_at(spec.envelope, angle, phase)
    impulse = float(knobs.get("impulse", impulse))
    a = math.radians(angle)
    text = (f"pushes: [{{start: {start!r}, duration: {duration!r}, impulse: {impulse!r}, "
            f"force: [0.0, 0.0, 0.0], direction: [{math.cos(a)!r}, {math.sin(a)!r}, 0.0]}}]")
    return text, start + duration


def path_override(path: str, value, controller_tag: str) -> str:
    """A YAML override setting the scenario field at dotted `path` to `value`; a path into the
    controller carries the base controller's tag (a controller override must)."""
    keys = path.split(".")
    inner = value
    for k in reversed(keys[1:]):
        inner = {k: inner}
    flow = yaml.safe_dump(inner, default_flow_style=True, width=math.inf).strip()
    if flow.endswith("\n..."):
        flow = flow[:-4].strip()
    if keys[0] == "controller":
        return f"controller: !{controller_tag} {flow}"
    return f"{keys[0]}: {flow}"


# ---------------------------------------------------------------------------------------------
# The spec.

@dataclass
class SweepSpec:
    """A sweep: the base scenario file and how each case varies it (see the module docstring).

    Exactly one of grid ({variable: [values]}), random ({cases, seed, draws}) and cases
    ([{variable: value}]) is given. settle [s]: run each case until its push's end plus this
    (None: the base scenario's duration). phase_clock: {start [s], period [s]} for push.phase;
    envelope: {direction_deg: [...], impulse: [...] N s} for push.envelope_fraction, or with
    phase: [...] and impulse [[one per phase] per direction] for an envelope that depends on
    push.phase.
    timeout [s]: each case's wall-clock budget (None: none); a case past it is `timed_out`.
    """

    name: str
    base: pathlib.Path
    overrides: list[str] = field(default_factory=list)
    grid: dict | None = None
    random: dict | None = None
    cases: list | None = None
    settle: float | None = None
    phase_clock: dict | None = None
    envelope: dict | None = None
    timeout: float | None = None
    source: str = "spec"

    def variables(self) -> list[str]:
        """Every variable a case may set, in spec order."""
        if self.grid is not None:
            return list(self.grid)
        if self.random is not None:
            return list(self.random["draws"])
        return list(dict.fromkeys(k for c in self.cases for k in c))

    def validate(self, where: str = "") -> None:
        """Raises ValueError("<yaml path>: ...") for the first bad value."""
        from m2v2 import params as check
        p = (lambda key: f"{where}.{key}" if where else key)
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"{p('name')}: expected a non-empty string, got {self.name!r}")
        if not self.base.is_file():
            raise ValueError(f"{p('base')}: scenario file not found: '{self.base}'")
        if not isinstance(self.overrides, list) or not all(isinstance(t, str) for t in self.overrides):
            raise ValueError(f"{p('overrides')}: expected a list of YAML texts (strings)")
        given = [k for k in ("grid", "random", "cases") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"{where or 'spec'}: expected exactly one of grid, random, cases; got "
                             f"{', '.join(given) or 'none'}")
        if self.settle is not None:
            check.positive(where, "settle", self.settle)
        if self.timeout is not None:
            check.positive(where, "timeout", self.timeout)
        if self.phase_clock is not None:
            _mapping(self.phase_clock, p("phase_clock"), ("start", "period"))
            check.nonnegative(p("phase_clock"), "start", self.phase_clock["start"])
            check.positive(p("phase_clock"), "period", self.phase_clock["period"])
        if self.envelope is not None:
            env, e = self.envelope, p("envelope")
            phased = isinstance(env, dict) and "phase" in env
            _mapping(env, e, ("direction_deg", "impulse", "phase") if phased else ("direction_deg", "impulse"))
            n = len(env["direction_deg"]) if isinstance(env["direction_deg"], list) else 0
            check.vector(e, "direction_deg", env["direction_deg"], max(n, 1))
            if not phased:
                check.vector(e, "impulse", env["impulse"], max(n, 1), lo=0.0)
            else:
                m = len(env["phase"]) if isinstance(env["phase"], list) else 0
                check.vector(e, "phase", env["phase"], max(m, 1))
                if not isinstance(env["impulse"], list) or len(env["impulse"]) != n:
                    raise ValueError(f"{e}.impulse: expected {n} rows (one per direction) of {m} numbers "
                                     f"(one per phase)")
                for i, row in enumerate(env["impulse"]):
                    check.vector(e, f"impulse[{i}]", row, m, lo=0.0)
        if self.grid is not None:
            if not isinstance(self.grid, dict) or not self.grid:
                raise ValueError(f"{p('grid')}: expected a mapping of variable: [values]")
            for k, values in self.grid.items():
                self._check_variable(k, p(f"grid.{k}"))
                if not isinstance(values, list) or not values:
                    raise ValueError(f"{p(f'grid.{k}')}: expected a non-empty list of values, got {values!r}")
        elif self.random is not None:
            r = p("random")
            _mapping(self.random, r, ("cases", "seed", "draws"))
            check.integer(r, "cases", self.random["cases"], lo=1)
            check.integer(r, "seed", self.random["seed"], lo=0)
            draws = self.random["draws"]
            if not isinstance(draws, dict) or not draws:
                raise ValueError(f"{r}.draws: expected a mapping of variable: {{distribution: ...}}")
            for k, dist in draws.items():
                self._check_variable(k, f"{r}.draws.{k}")
                _check_distribution(dist, f"{r}.draws.{k}")
        else:
            if not isinstance(self.cases, list) or not self.cases:
                raise ValueError(f"{p('cases')}: expected a non-empty list of {{variable: value}} mappings")
            for i, c in enumerate(self.cases):
                if not isinstance(c, dict):
                    raise ValueError(f"{p(f'cases[{i}]')}: expected a mapping of variable: value, got {c!r}")
                for k in c:
                    self._check_variable(k, p(f"cases[{i}].{k}"))

    def _check_variable(self, name, where: str) -> None:
        if not isinstance(name, str) or not name or any(not part.isidentifier() for part in name.split(".")):
            raise ValueError(f"{where}: expected a variable name (push.<knob> or a dotted scenario path), got {name!r}")
        if name.startswith("push."):
            knob = name[len("push."):]
            if knob not in _PUSH_KNOBS:
                raise ValueError(f"{where}: unknown push knob '{knob}'; the knobs are {', '.join(_PUSH_KNOBS)}")
            if knob == "phase" and self.phase_clock is None:
                raise ValueError(f"{where}: push.phase needs the spec's phase_clock: {{start, period}}")
            if knob == "envelope_fraction" and self.envelope is None:
                raise ValueError(f"{where}: push.envelope_fraction needs the spec's envelope: "
                                 f"{{direction_deg, impulse}}")
            if (knob == "envelope_fraction" and isinstance(self.envelope, dict) and "phase" in self.envelope
                    and "push.phase" not in self.variables()):
                raise ValueError(f"{where}: an envelope with a phase axis needs push.phase among the variables")
        elif name.split(".")[0] == "pushes":
            raise ValueError(f"{where}: vary pushes with the push.<knob> variables ({', '.join(_PUSH_KNOBS)})")


def _mapping(value, where: str, keys: Iterable[str]) -> None:
    keys = tuple(keys)
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected a mapping with {', '.join(keys)}")
    for k in keys:
        if k not in value:
            raise ValueError(f"{where}: missing '{k}'")
    extra = set(value) - set(keys)
    if extra:
        raise ValueError(f"{where}: unknown key '{sorted(extra)[0]}'; expected {', '.join(keys)}")


def _check_distribution(dist, where: str) -> None:
    from m2v2 import params as check
    if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in _DISTRIBUTIONS:
        raise ValueError(f"{where}: expected one of {{uniform: [lo, hi]}}, {{integers: [lo, hi]}}, "
                         f"{{choice: [...]}}, got {dist!r}")
    (kind, arg), = dist.items()
    if not isinstance(arg, list) or (kind != "choice" and len(arg) != 2) or not arg:
        expected = "a non-empty list" if kind == "choice" else "[lo, hi]"
        raise ValueError(f"{where}.{kind}: expected {expected}, got {arg!r}")
    if kind == "uniform":
        lo, hi = arg
        n = len(lo) if isinstance(lo, list) else None
        if n is None:
            check.number(where, f"{kind}[0]", lo)
            check.number(where, f"{kind}[1]", hi, lo=lo)
        else:
            check.vector(where, f"{kind}[0]", lo, n)
            check.vector(where, f"{kind}[1]", hi, n)
            if any(h < low for low, h in zip(lo, hi, strict=True)):
                raise ValueError(f"{where}.{kind}: expected lo <= hi elementwise, got {arg!r}")
    elif kind == "integers":
        check.integer(where, f"{kind}[0]", arg[0])
        check.integer(where, f"{kind}[1]", arg[1], lo=arg[0] + 1)


_SPEC_KEYS = ("name", "base", "overrides", "grid", "random", "cases", "settle", "phase_clock", "envelope",
              "timeout")


def load_spec(filename: str | pathlib.Path) -> SweepSpec:
    """Reads and validates a sweep spec file; raises SpecError("<file>: <yaml path>: ...")."""
    path = pathlib.Path(filename)
    if not path.is_file():
        raise SpecError(f"sweep spec not found: '{filename}'")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise SpecError(f"{path}: YAML syntax error{at}: {getattr(e, 'problem', None) or e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SpecError(f"{path}: cannot read it as text ({e})") from None
    return spec_from_dict(data, path.parent, str(path))


def spec_from_dict(data, root: pathlib.Path | str = ".", source: str = "spec") -> SweepSpec:
    """A validated SweepSpec from a parsed mapping; `base` is relative to `root`."""
    if not isinstance(data, dict):
        raise SpecError(f"{source}: expected a mapping with {', '.join(_SPEC_KEYS)}")
    unknown = [k for k in data if k not in _SPEC_KEYS]
    if unknown:
        raise SpecError(f"{source}: {unknown[0]}: unknown key; expected one of {', '.join(_SPEC_KEYS)}")
    if "base" not in data or not isinstance(data["base"], str):
        raise SpecError(f"{source}: base: expected the base scenario file (a path relative to the spec)")
    kw = {k: v for k, v in data.items() if k != "base"}
    kw.setdefault("name", pathlib.Path(source).stem)
    spec = SweepSpec(base=pathlib.Path(root) / data["base"], source=source, **kw)
    try:
        spec.validate()
    except ValueError as e:
        raise SpecError(f"{source}: {e}") from None
    return spec


# ---------------------------------------------------------------------------------------------
# Cases.

@dataclass
class Case:
    """One run: its id, the variables' values, the override texts on the base and the full
    resolved scenario (YAML) they give; `key` is a hash of that text; timeout [s]: its
    wall-clock budget (None: none)."""

    case_id: str
    values: dict
    overrides: list[str]
    scenario: str
    key: str = ""
    timeout: float | None = None

    def __post_init__(self):
        if not self.key:
            self.key = hashlib.sha256(f"{self.case_id}\n{self.scenario}".encode()).hexdigest()[:16]


def case_values(spec: SweepSpec) -> list[dict]:
    """Each case's {variable: value}, in case order."""
    if spec.grid is not None:
        names = list(spec.grid)
        return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*spec.grid.values())]
    if spec.random is not None:
        r = spec.random
        out = []
        for i in range(r["cases"]):
            rng = np.random.default_rng([r["seed"], i])
            out.append({k: draw(d, rng) for k, d in r["draws"].items()})
        return out
    return [dict(c) for c in spec.cases]


def case_overrides(spec: SweepSpec, base, values: dict) -> list[str]:
    """The YAML override texts (after the spec's own) that give the case `values` on the
    base Scenario `base`."""
    texts = []
    knobs = {k[len("push."):]: v for k, v in values.items() if k.startswith("push.")}
    for k, v in values.items():
        if not k.startswith("push."):
            texts.append(path_override(k, v, type(base.controller).__name__))
    end = None
    if knobs:
        from m2v2.robot.push_disturbance import Push
        text, end = push_override(base.pushes[0] if base.pushes else Push(), knobs, spec)
        texts.append(text)
    elif base.pushes:
        end = max(p.start + p.duration for p in base.pushes)
    if spec.settle is not None and end is not None:
        texts.append(f"duration: {end + spec.settle!r}")
    return texts


def make_cases(spec: SweepSpec, prefix: str = "") -> list[Case]:
    """Resolves every case of `spec` into its scenario text. Raises SpecError naming the case
    and the scenario's culprit if a case's scenario is invalid (before anything runs)."""
    from m2v2.experiments.scenario import ScenarioError, dump_scenario, load_scenario
    from m2v2.model import ModelError
    try:
        base = load_scenario(spec.base, data=spec.overrides)
    except (ScenarioError, ModelError) as e:
        raise SpecError(f"{spec.source}: base: {e}") from None
    cases = []
    for i, values in enumerate(case_values(spec)):
        # Not zero-padded to the case count: case i keeps its id (and key) when a rerun asks
        # for more cases, so the finished ones are skipped.
        case_id = f"{prefix}{i}"
        texts = case_overrides(spec, base, values)
        try:
            scenario = load_scenario(spec.base, data=[*spec.overrides, *texts])
            scenario.robot.model_error.validate("robot.model_error")  # not yet in Scenario.validate
        except (ScenarioError, ModelError, ValueError) as e:
            raise SpecError(f"{spec.source}: case {case_id} ({_describe(values)}): {e}") from None
        cases.append(Case(case_id, values, [*spec.overrides, *texts], dump_scenario(scenario),
                          timeout=spec.timeout))
    return cases


def _describe(values: dict) -> str:
    return ", ".join(f"{k}={_short(v)}" for k, v in values.items())


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_short(x) for x in v) + "]"
    return str(v)


# ---------------------------------------------------------------------------------------------
# Running one case (in a worker).

@dataclass
class CaseOutput:
    """What a worker sends back: the table row and, for a case that did not stay up, its
    files {name: bytes} (scenario.yaml, logs.npz, error.txt) to keep beside the table."""

    row: dict
    files: dict = field(default_factory=dict)


def run_case(case: Case) -> CaseOutput:
    """Runs one case from its scenario text; never raises for the case's own failure (an
    exception in the simulation is an `error` row with its traceback)."""
    start = time.perf_counter()
    row = {"case": case.case_id, "key": case.key, **{k: _cell(v) for k, v in case.values.items()}}
    files = {}
    try:
        from m2v2.experiments.runner import run_scenario
        from m2v2.experiments.scenario import load_scenario
        scenario = load_scenario(data=case.scenario)
        result = run_scenario(scenario, plots=False, wall_time_limit=case.timeout)
        first_push = min((p.start for p in scenario.pushes), default=0.0)
        row.update(push_columns(scenario))
        row.update(outcome=result.outcome.name.lower(), recovered=result.stood,
                   fall_time=_num(result.fall_time), end_time=_num(result.sim_time),
                   steps=_num(result.steps_taken), **_margins(result.logs, first_push), error="")
        if not result.stood:
            with tempfile.TemporaryDirectory() as tmp:
                files["logs.npz"] = result.logs.save_npz(pathlib.Path(tmp) / "logs.npz").read_bytes()
    except Exception as e:  # noqa: BLE001 -- any exception is this case's result, not the sweep's end
        row.update(outcome=ERROR, recovered=False, fall_time=math.nan, end_time=math.nan, steps=math.nan,
                   margin_min=math.nan, margin_final=math.nan, error=" ".join(f"{type(e).__name__}: {e}".split())[:300])
        files["error.txt"] = traceback.format_exc().encode()
    row["wall_time"] = time.perf_counter() - start
    if files:
        files["scenario.yaml"] = case.scenario.encode()
    row["overrides"] = "\n".join(case.overrides)
    row["scenario"] = case.scenario
    return CaseOutput(row, files)


def push_columns(scenario) -> dict:
    """The first push as it was applied (whatever knobs made it): push_impulse [N s],
    push_direction_deg (0 forward, 90 left), push_start [s]; NaN without a push."""
    if not scenario.pushes:
        return {"push_impulse": math.nan, "push_direction_deg": math.nan, "push_start": math.nan}
    p = scenario.pushes[0]
    j = p.impulse_vector()
    return {"push_impulse": float(np.linalg.norm(j)), "push_direction_deg": math.degrees(math.atan2(j[1], j[0])),
            "push_start": float(p.start)}


def _num(v) -> float:
    return math.nan if v is None else float(v)


def _cell(v):
    """A table cell: numbers and strings as they are, lists as JSON."""
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def _margins(logs, after: float) -> dict:
    """The 1-step capturability margin (capture-region area [m^2]) at its least from the first
    push on, and at the end; NaN for a controller without one."""
    if "capturability_margin" not in logs.data or len(logs["capturability_margin"]) == 0:
        return {"margin_min": math.nan, "margin_final": math.nan}
    m, t = logs["capturability_margin"][:, 0], logs.t("capturability_margin")
    window = m[t >= after] if np.any(t >= after) else m
    return {"margin_min": float(np.min(window)), "margin_final": float(m[-1])}


# ---------------------------------------------------------------------------------------------
# Running many (in the parent).

JOURNAL = "cases.jsonl"


@dataclass
class SweepResult:
    """A finished sweep: the table (one row per case, this sweep's cases only), where it is,
    and how many cases this call ran and skipped."""

    table: object  # pandas.DataFrame
    table_path: pathlib.Path
    out_dir: pathlib.Path
    ran: int
    skipped: int

    def summary(self) -> str:
        """A few lines: counts by outcome, the failures with their logs."""
        t = self.table
        n = len(t)
        rec = int(t["recovered"].sum()) if n else 0
        counts = t["outcome"].value_counts().to_dict() if n else {}
        lines = [f"{n} cases ({self.ran} run now, {self.skipped} already finished): {rec} recovered "
                 f"({rec / n:.0%})" if n else "no cases",
                 "  outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))]
        bad = t[~t["recovered"].astype(bool)] if n else t
        for _, r in bad.head(20).iterrows():
            what = (r["error"] if r["outcome"] == ERROR else
                    f"fell at {r['fall_time']:.2f} s" if r["outcome"] == "fell" else
                    f"timed out at {r['end_time']:.2f} s simulated" if r["outcome"] == TIMED_OUT else r["outcome"])
            lines.append(f"  case {r['case']}: {what}; logs in {self.out_dir / 'cases' / str(r['case'])}/")
        if len(bad) > 20:
            lines.append(f"  ... and {len(bad) - 20} more (see the table)")
        lines.append(f"table: {self.table_path}")
        return "\n".join(lines)


def read_journal(out_dir: pathlib.Path) -> dict[str, dict]:
    """{case id: its latest row} from the journal (a torn last line, from a killed sweep, is
    ignored)."""
    rows = {}
    path = pathlib.Path(out_dir) / JOURNAL
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["case"]] = row
    return rows


def write_table(rows: list[dict], path: pathlib.Path, first: Sequence[str] = ("case", "key")):
    """Writes the rows as CSV or Parquet (by suffix), columns `first` first (the inputs) and
    the scenario text last, and returns the DataFrame."""
    import pandas as pd
    table = pd.DataFrame(rows)
    if len(table):
        tail = [c for c in ("overrides", "scenario") if c in table]
        head = [c for c in first if c in table]
        table = table[head + [c for c in table.columns if c not in head and c not in tail] + tail]
    if path.suffix == ".parquet":
        try:
            table.to_parquet(path, index=False)
        except ImportError as e:
            raise OSError(f"cannot write '{path}': Parquet needs pyarrow ({e}); "
                          f"'pip install pyarrow' or use a .csv table") from None
    else:
        table.to_csv(path, index=False)
    return table


def read_table(path: str | pathlib.Path):
    """A sweep table (CSV or Parquet) as a DataFrame."""
    import pandas as pd
    path = pathlib.Path(path)
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path, keep_default_na=True)


class _LocalPool:
    """A spawn-context process pool (pydrake is not fork-safe once threads exist)."""

    def __init__(self, workers: int):
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))

    def submit(self, case):
        return self.pool.submit(run_case, case)

    def as_completed(self, futures):
        from concurrent.futures import as_completed
        return as_completed(futures)

    def close(self):
        self.pool.shutdown(cancel_futures=True)


class _DaskPool:
    """Cases as tasks on an existing Dask distributed cluster (its scheduler address or a
    Client); every case is one task, so the scheduler balances them and survives a worker's
    death (it reschedules; a case that kills workers repeatedly becomes an error row)."""

    def __init__(self, dask):
        from distributed import Client
        self.own = not isinstance(dask, Client)
        self.client = Client(dask) if self.own else dask

    def submit(self, case):
        # A fresh key per submission: a retried case must not get back a result the scheduler
        # still holds under its old key.
        return self.client.submit(run_case, case, pure=False, key=f"m2v2-case-{case.case_id}-{uuid.uuid4().hex[:12]}")

    def as_completed(self, futures):
        from distributed import as_completed
        return as_completed(futures)

    def close(self):
        if self.own:
            self.client.close()


def open_pool(workers: int | None = None, dask=None):
    """A pool to hand to several run_cases calls (e.g. the steps of a bisection), so worker
    processes start once: local spawn processes (default: all cores) or the Dask cluster
    `dask` (an address or a Client). Close it with .close()."""
    import os
    return _DaskPool(dask) if dask is not None else _LocalPool(workers or os.cpu_count() or 1)


def run_cases(cases: list[Case], out_dir: str | pathlib.Path, workers: int | None = None, dask=None,
              table: str = "results.csv", progress: bool = True, retry_errors: bool = False,
              description: str = "sweep", pool=None) -> SweepResult:
    """Runs `cases` (those not already in out_dir's journal with the same scenario), in
    `workers` local processes (default: all cores) or on the Dask cluster `dask` (a scheduler
    address or a distributed.Client), and writes the table `out_dir/table`.

    A progress bar shows cases done, recovered so far and the time left. Cases that did not
    stay up keep their files in out_dir/cases/<id>/. retry_errors: run `error` and
    `timed_out` cases again.
    pool: one from open_pool, used (and left open) instead of workers and dask.
    """
    from tqdm import tqdm

    from m2v2.experiments.runner import prepare_out_dir
    out = prepare_out_dir(out_dir)
    table_path = out / table
    done = read_journal(out)
    todo = [c for c in cases if not (c.case_id in done and done[c.case_id]["key"] == c.key
                                     and not (retry_errors and done[c.case_id]["outcome"] in RETRIED))]
    skipped = len(cases) - len(todo)
    ids = {c.case_id for c in cases}
    rows = {k: v for k, v in done.items() if k in ids}
    todo_ids = {c.case_id for c in todo}
    recovered = sum(bool(r["recovered"]) for k, r in rows.items() if k not in todo_ids)
    rows = {k: r for k, r in rows.items() if k not in todo_ids}
    bar = tqdm(total=len(cases), initial=skipped, desc=description, unit="case", disable=not progress,
               dynamic_ncols=True, smoothing=0.1)
    bar.set_postfix_str(f"recovered {recovered}/{skipped}")
    n_done = skipped
    own_pool = pool is None
    try:
        if todo:
            if pool is None:
                pool = open_pool(workers, dask)
            futures = {pool.submit(c): c for c in todo}
            with open(out / JOURNAL, "a") as journal:
                for future in pool.as_completed(list(futures)):
                    case = futures[future]
                    try:
                        output = future.result()
                    except Exception as e:  # noqa: BLE001 -- a dead worker: this case's error, not the sweep's
                        output = CaseOutput(
                            {"case": case.case_id, "key": case.key, **{k: _cell(v) for k, v in case.values.items()},
                             "outcome": ERROR, "recovered": False, "fall_time": math.nan, "end_time": math.nan,
                             "steps": math.nan, "margin_min": math.nan, "margin_final": math.nan,
                             "error": " ".join(f"worker failed: {type(e).__name__}: {e}".split())[:300],
                             "wall_time": math.nan, "overrides": "\n".join(case.overrides),
                             "scenario": case.scenario},
                            {"scenario.yaml": case.scenario.encode(), "error.txt": traceback.format_exc().encode()})
                    row = output.row
                    if output.files:
                        case_dir = out / "cases" / case.case_id
                        case_dir.mkdir(parents=True, exist_ok=True)
                        for name, data in output.files.items():
                            (case_dir / name).write_bytes(data)
                        row["logs"] = str(case_dir.relative_to(out))
                    else:
                        row["logs"] = ""
                    journal.write(json.dumps(row, default=_json_default) + "\n")
                    journal.flush()
                    rows[case.case_id] = row
                    n_done += 1
                    recovered += bool(row["recovered"])
                    bar.set_postfix_str(f"recovered {recovered}/{n_done}", refresh=False)
                    bar.update(1)
    finally:
        bar.close()
        if own_pool and pool is not None:
            pool.close()
    ordered = [rows[c.case_id] for c in cases if c.case_id in rows]
    inputs = list(dict.fromkeys(k for c in cases for k in c.values))
    frame = write_table(ordered, table_path, ["case", "key", *inputs])
    return SweepResult(frame, table_path, out, ran=len(todo), skipped=skipped)


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(f"not JSON serializable: {type(v).__name__}")


def run_sweep(spec: SweepSpec | str | pathlib.Path, out_dir: str | pathlib.Path | None = None,
              workers: int | None = None, dask=None, table: str = "results.csv", progress: bool = True,
              retry_errors: bool = False, timeout: float | None = None) -> SweepResult:
    """Runs a sweep spec (a SweepSpec or its file) into out_dir (default out/sweeps/<name>);
    see run_cases. timeout [s]: each case's wall-clock budget, instead of the spec's. Raises
    SpecError for a bad spec or a case with an invalid scenario."""
    from m2v2.experiments.runner import safe_name
    if pathlib.Path(table).name != table or pathlib.Path(table).suffix not in (".csv", ".parquet"):
        raise SpecError(f"table: expected a file name ending in .csv or .parquet, got '{table}'")
    if table.endswith(".parquet"):
        import importlib.util
        if importlib.util.find_spec("pyarrow") is None:   # found out before the runs, not after
            raise SpecError(f"table: '{table}' needs pyarrow ('pip install m2v2[parquet]'), or use a .csv table")
    if timeout is not None and not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise SpecError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    if timeout is not None:
        spec.timeout = float(timeout)
    cases = make_cases(spec)
    out = pathlib.Path(out_dir) if out_dir is not None else pathlib.Path("out") / "sweeps" / safe_name(spec.name)
    return run_cases(cases, out, workers=workers, dask=dask, table=table, progress=progress,
                     retry_errors=retry_errors, description=spec.name)


__all__ = ["Case", "CaseOutput", "SpecError", "SweepResult", "SweepSpec", "load_spec", "make_cases", "open_pool",
           "read_table", "run_case", "run_cases", "run_sweep", "spec_from_dict"]
