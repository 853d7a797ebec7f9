"""Push-recovery envelopes by bisection on top of the sweep machinery, the model's own 1-step
bound, and the plots: the envelope per direction in polar form beside m omega0 d_1, and
success-rate maps of a sweep table over two of its inputs.

Every bisection step of every (direction, pulse) search is one sweep case in one output
folder, so the searches run side by side on the sweep's workers (local or Dask), and a rerun
replays the finished steps from the journal instead of simulating them again.
"""

import math
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from m2v2.experiments.sweep import make_cases, open_pool, run_cases, spec_from_dict


@dataclass
class Search:
    """One bisection: the largest impulse [N s] recovered for a push along direction_deg
    (0 forward, 90 to the left) of `duration` s. lo recovered (0 is assumed to), hi fell
    (None until the top of the range has been tried)."""

    label: str
    direction_deg: float
    duration: float
    high: float
    lo: float = 0.0
    hi: float | None = None
    steps: int = 0
    unbounded: bool = False     # even `high` was recovered
    tried: list[float] = field(default_factory=list)   # impulses run, in order [N s]

    def next_impulse(self) -> float:
        """The impulse to try next [N s]."""
        return self.high if self.hi is None else 0.5 * (self.lo + self.hi)

    def record(self, impulse: float, recovered: bool) -> None:
        """Narrows the interval with one result."""
        self.tried.append(impulse)
        if self.hi is None and recovered:
            self.lo, self.unbounded = impulse, True
        elif self.hi is None:
            self.hi = impulse
        elif recovered:
            self.lo = impulse
        else:
            self.hi = impulse
        self.steps += 1


def bisect_envelopes(base: str | pathlib.Path, directions_deg: Sequence[float], durations: Sequence[float],
                     out_dir: str | pathlib.Path, high: float = 80.0, iterations: int = 6,
                     overrides: Sequence[str] = (), settle: float = 2.0, workers: int | None = None, dask=None,
                     progress: bool = True) -> list[Search]:
    """Bisects, for each direction [deg] and pulse length [s], the largest impulse after which
    the robot of scenario `base` (its first push edited) is still up `settle` s after the push.
    Resolution high / 2^iterations; `iterations` + 1 runs per search, all searches of a step in
    parallel. Assumes recovery is monotonic in the impulse (spot-check it near the edge)."""
    searches = [Search(f"d{d:+.0f}_p{p:g}", float(d), float(p), high) for d in directions_deg for p in durations]
    pool = open_pool(workers, dask)   # worker processes start once for all the steps
    try:
        for step in range(iterations + 1):
            active = [s for s in searches if not s.unbounded and s.steps <= iterations]
            if not active:
                break
            tried = [s.next_impulse() for s in active]
            cases = [_push_case(base, overrides, settle, s, impulse, f"{s.label}_s{step}_", "envelope")
                     for s, impulse in zip(active, tried, strict=True)]
            result = run_cases(cases, out_dir, pool=pool, progress=progress, table=f"bisection_step{step}.csv",
                               description=f"envelope step {step + 1}/{iterations + 1}")
            outcome = _recovered(result)
            for s, impulse, case in zip(active, tried, cases, strict=True):
                s.record(impulse, outcome[case.case_id])
    finally:
        pool.close()
    return searches


def probe_below(base: str | pathlib.Path, searches: list[Search], impulses: Sequence[float],
                out_dir: str | pathlib.Path, overrides: Sequence[str] = (), settle: float = 2.0,
                workers: int | None = None, dask=None, progress: bool = True) -> list[list[float]]:
    """The monotonicity check the bisection assumes: for each finished search, runs the probe
    `impulses` [N s] below its largest recovered one that the bisection did not itself try
    (its steps halve from `high`, so it never tries small ones) and returns, per search, the
    probe impulses that fell, ascending ([] : every probe recovered). A fall below the edge
    means the envelope overstates that cell."""
    tried = [(i, impulse) for i, s in enumerate(searches) for impulse in sorted(float(j) for j in impulses)
             if impulse < s.lo and impulse not in s.tried]
    if not tried:
        return [[] for _ in searches]
    cases = [_push_case(base, overrides, settle, searches[i], impulse, f"{searches[i].label}_probe{impulse:g}_",
                        "probe") for i, impulse in tried]
    pool = open_pool(workers, dask)
    try:
        result = run_cases(cases, out_dir, pool=pool, progress=progress, table="probes.csv",
                           description="probes below the edges")
    finally:
        pool.close()
    outcome = _recovered(result)
    fell = [[] for _ in searches]
    for (i, impulse), case in zip(tried, cases, strict=True):
        if not outcome[case.case_id]:
            fell[i].append(impulse)
    return fell


def _push_case(base, overrides: Sequence[str], settle: float, s: Search, impulse: float, prefix: str, what: str):
    """The sweep case of `base` with its first push along s's direction, s's duration and
    `impulse` [N s], judged `settle` s after the push; its id starts with `prefix`."""
    spec = spec_from_dict({"base": str(base), "overrides": list(overrides), "settle": settle,
                           "cases": [{"push.direction_deg": s.direction_deg, "push.duration": s.duration,
                                      "push.impulse": impulse}]}, source=f"{what} {s.label}")
    (case,) = make_cases(spec, prefix=prefix)
    return case


def _recovered(result) -> dict[str, bool]:
    """{case id: whether it stayed up} of a finished run_cases."""
    return dict(zip(result.table["case"].astype(str), result.table["recovered"].astype(bool), strict=True))


def envelope_rows(searches: list[Search]) -> list[dict]:
    """The envelope as table rows: direction, pulse, largest recovered and least fallen [N s]."""
    return [{"direction_deg": s.direction_deg, "duration": s.duration,
             "recovered": math.inf if s.unbounded else s.lo,
             "fell": s.hi if s.hi is not None else math.nan,
             "resolution": (s.hi - s.lo) if s.hi is not None else math.nan} for s in searches]


def lipm_one_step_bound(scenario) -> tuple[float, dict]:
    """m omega0 d_1 [N s], the 3D-LIPM's largest impulse from which one step captures, with
    d_1 = r_max + l_max exp(-omega0 t_s) from the balance or walking controller's
    capture-region parameters and minimum swing time, on the controller's own (nominal) model; and those
    parameters."""
    from m2v2.capturability.capture_region import omega0_of
    from m2v2.capturability.n_step import capture_radius
    from m2v2.control.support_geometry import controller_plant
    from m2v2.model import nominal_com_height
    p = scenario.controller.capture_region
    plant = controller_plant()
    z0 = p.z0 if p.z0 is not None else nominal_com_height(
        plant, plant.GetModelInstanceByName("m2v2"), scenario.initial.posture)
    w = omega0_of(z0)
    task = getattr(scenario.controller, "balance", None) or scenario.controller.walking
    t_s = task.min_swing_time
    d1 = capture_radius(1, p.r_max, p.l_max, w, t_s)
    m = plant.CalcTotalMass(plant.CreateDefaultContext())
    return m * w * d1, {"m": m, "omega0": w, "r_max": p.r_max, "l_max": p.l_max, "t_s": t_s, "d1": d1}


def bin_edges(values: np.ndarray, bins: int) -> np.ndarray:
    """Bin edges for a success map: one bin per distinct value, centred on it, when there are
    at most 2 * bins of them (a grid sweep); else `bins` equal bins over the range."""
    distinct = np.unique(values)
    if len(distinct) <= 2 * bins:
        if len(distinct) == 1:
            return np.array([distinct[0] - 0.5, distinct[0] + 0.5])
        mid = 0.5 * (distinct[1:] + distinct[:-1])
        return np.r_[2 * distinct[0] - mid[0], mid, 2 * distinct[-1] - mid[-1]]
    return np.linspace(distinct[0], distinct[-1] + 1e-9 * max(1.0, abs(distinct[-1])), bins + 1)


def success_rate_grid(x: np.ndarray, y: np.ndarray, ok: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Per-bin success rate (NaN where a bin is empty) and counts, shape (len(y_edges) - 1,
    len(x_edges) - 1)."""
    total, _, _ = np.histogram2d(y, x, bins=[y_edges, x_edges])
    good, _, _ = np.histogram2d(y, x, bins=[y_edges, x_edges], weights=ok.astype(float))
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(total > 0, good / total, np.nan)
    return rate, total


# ---------------------------------------------------------------------------------------------
# Plots (thin wrappers).

def plot_envelope_polar(rows: list[dict], bound: float, path: str | pathlib.Path, title: str = "") -> pathlib.Path:
    """Polar plot of the largest recovered impulse per direction (one line per pulse length)
    beside the model's 1-step bound m omega0 d_1 (a circle: the bound has no direction)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="polar")
    theta = np.linspace(0, 2 * np.pi, 361)
    ax.plot(theta, np.full_like(theta, bound), "k--", label=f"1-step LIPM bound m ω0 d1 = {bound:.1f} N s")
    for duration in sorted({r["duration"] for r in rows}):
        sel = sorted((r for r in rows if r["duration"] == duration), key=lambda r: r["direction_deg"])
        a = np.radians([r["direction_deg"] for r in sel])
        j = np.array([r["recovered"] for r in sel], dtype=float)
        if len(sel) > 2:
            a, j = np.r_[a, a[:1]], np.r_[j, j[:1]]
        ax.plot(a, np.where(np.isinf(j), bound * 1.5, j), "o-", label=f"recovered, {duration:g} s pulse")
    finite = [r["recovered"] for r in rows if math.isfinite(r["recovered"])]
    ax.set_rmax(1.15 * max([bound, *finite]) if math.isfinite(bound) else 1.15 * max(finite, default=1.0))
    ax.set_theta_zero_location("N")   # forward (+x) up, the robot's left (+y) to the left
    ax.set_title(title or "push-recovery envelope [N s] (0° forward, 90° left)")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.15), fontsize=8)
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_success_map(table, x: str, y: str, path: str | pathlib.Path, x_bins: int = 12, y_bins: int = 10,
                     title: str = "") -> pathlib.Path:
    """Success rate of a sweep table over inputs `x` and `y` (column names, e.g.
    push.direction_deg and push.impulse), binned; empty bins blank, counts written in."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xs, ys = table[x].astype(float).to_numpy(), table[y].astype(float).to_numpy()
    ok = table["recovered"].astype(bool).to_numpy()
    keep = np.isfinite(xs) & np.isfinite(ys)          # cases that did not set x or y
    xs, ys, ok = xs[keep], ys[keep], ok[keep]
    if len(xs) == 0:
        raise ValueError(f"no case sets both {x} and {y}")
    x_edges, y_edges = bin_edges(xs, x_bins), bin_edges(ys, y_bins)
    rate, count = success_rate_grid(xs, ys, ok, x_edges, y_edges)
    fig, ax = plt.subplots(figsize=(7, 5))
    mesh = ax.pcolormesh(x_edges, y_edges, rate, vmin=0, vmax=1, cmap="RdYlGn")
    for i in range(count.shape[0]):
        for k in range(count.shape[1]):
            if count[i, k]:
                ax.text(0.5 * (x_edges[k] + x_edges[k + 1]), 0.5 * (y_edges[i] + y_edges[i + 1]),
                        f"{int(count[i, k])}", ha="center", va="center", fontsize=7)
    ax.scatter(xs[~ok], ys[~ok], marker="x", color="k", s=12, label="not recovered")
    fig.colorbar(mesh, ax=ax, label="recovered fraction")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title or f"success rate over ({x}, {y}); numbers: cases per bin")
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
