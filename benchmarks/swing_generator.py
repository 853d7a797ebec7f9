"""The walking swing's horizontal reference, offline: the single acceleration vector
(`bang_zero_bang_step`) against one profile per axis (`synchronized_step`).

Prints, for BUILD_NOTES.md ("The recovery swing that circles its target"):
- with OUT: the run's logged step targets replayed through both generators from the logged
  reference at --start (1 ms ticks, the recovery step's limits): closest approach, arrival;
- over random reference states (seeded): how far the per-axis time to touchdown is from the
  time the reference takes, and the largest rate change not explained by the returned
  acceleration (a velocity step the joint PD would see);
- from rest, the same velocity step; how often one axis's time rises with its share above
  its least share (the bisection's assumption); the split's time against the best on a grid
  of shares (which may lie below an axis's least share);
- from rest to targets in every direction: the arrival against the continuous profile's
  time, the largest distance off the straight segment and past the target, and the
  position step where an axis is put on its coordinate;
- the rejected alternative (one axis on the continuous braking curve sqrt(2 a d), put on
  the target only at a stoppable speed): how often it crosses the target and how late it
  arrives against the predicted time;
- the cost of a call of each generator (timeit).

    python benchmarks/swing_generator.py [OUT --start 4.296 --end 4.72] [--seed 0]
"""

import argparse
import math
import pathlib
import sys
import timeit

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

from m2v2.control.swing_controller import (  # noqa: E402
    _axis_min_share,
    _axis_rest_time,
    bang_zero_bang_step,
    bang_zero_bang_time,
    split_time,
    synchronized_split,
    synchronized_step,
)

DT, A, V = 0.001, 12.0, 2.4   # the walking recovery step: twice SwingParams' 6 m/s^2, 1.2 m/s


def _per_axis(p, v, target, a=A, vm=V, ticks=3000):
    """Ticks to rest on a still target, and the largest rate change [m/s] the returned
    acceleration does not explain."""
    jump = 0.0
    for k in range(ticks):
        p2, v2, acc, _ = synchronized_step(p, v, target, DT, a, vm)
        jump = max(jump, float(np.max(np.abs(v2 - v - acc * DT))))
        p, v = p2, v2
        if np.array_equal(p, target) and not v.any():
            return k + 1, jump
    return ticks, jump


def _continuous_curve_axis(d, v, a, vm, ticks=5000):
    """The rejected one-axis tick: aim for sqrt(2 a d) (the continuous braking curve), put on
    the target only when one tick's acceleration stops it. From 0 toward d [m] at v [m/s]:
    (times it crossed the target, ticks to rest on it)."""
    p, crossings, side = 0.0, 0, -1.0
    for k in range(ticks):
        g = d - p
        sign = 1.0 if g >= 0.0 else -1.0
        acc = min(max((sign * min(vm, math.sqrt(2.0 * a * abs(g))) - v) / DT, -a), a)
        nv = v + acc * DT
        p_new = p + 0.5 * (v + nv) * DT
        if ((d - p_new) * sign <= 0.0 or abs(g) < 1e-9) and abs(v) <= a * DT * (1 + 1e-9):
            return crossings, k + 1
        p, v = p_new, nv
        if (p - d) * side > 0.0:
            crossings, side = crossings + 1, -side
    return crossings, ticks


def replay(out: pathlib.Path, start: float, end: float) -> None:
    d = np.load(out / "logs.npz")
    tt, targets, desired = d["step_target__t"], d["step_target"], d["swing_foot_desired"]
    i = int(np.searchsorted(tt, start))
    p0 = desired[i, :2].copy()
    v0 = (desired[i, :2] - desired[i - 1, :2]) / (tt[i] - tt[i - 1])
    for name in ("single vector", "per axis"):
        p, v, t, rows = p0.copy(), v0.copy(), float(tt[i]), []
        while t < end:
            j = min(int(np.searchsorted(tt, t)), len(tt) - 1)
            target = targets[j, :2] if np.all(np.isfinite(targets[j, :2])) else targets[j - 1, :2]
            if name == "single vector":
                p, v, _ = bang_zero_bang_step(p, v, target, DT, A, V)
            else:
                p, v, _, _ = synchronized_step(p, v, target, DT, A, V)
            t += DT
            if np.all(np.isfinite(target)):   # (the step's end: no target logged)
                rows.append((t, float(np.linalg.norm(target - p))))
        rows = np.array(rows)
        k = int(np.argmin(rows[:, 1]))
        arrived = rows[rows[:, 1] < 1e-6]
        print(f"  replay {name:13s}: closest {100 * rows[k, 1]:.1f} cm at {rows[k, 0]:.3f} s; "
              + (f"at rest on the target from {arrived[0, 0]:.3f} s" if len(arrived) else "never on the target"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", nargs="?", type=pathlib.Path, help="a `m2v2 simulate` output folder")
    parser.add_argument("--start", type=float, default=4.296)
    parser.add_argument("--end", type=float, default=4.72)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    if args.out is not None:
        replay(args.out, args.start, args.end)

    errors, jumps = [], []
    for _ in range(600):
        g, v = rng.uniform(-0.5, 0.5, 2), rng.uniform(-1.5, 1.5, 2)
        ticks, jump = _per_axis(np.zeros(2), v, g)
        errors.append(synchronized_split(tuple(g), tuple(v), A, V)[2] - ticks * DT)
        jumps.append(jump)
    print(f"  600 random states (|g| <= 0.5 m, |v| <= 1.5 m/s): predicted time {1000 * min(errors):+.0f} to "
          f"{1000 * max(errors):+.0f} ms of the time taken; velocity step not in the acceleration up to "
          f"{max(jumps):.1g} m/s")
    case_ticks, v_case = _per_axis(np.zeros(2), np.array([1.2, 0.0]), np.array([0.126, 0.263]))
    p, v, x_max = np.zeros(2), np.array([1.2, 0.0]), 0.0
    for _ in range(case_ticks):
        p, v, _, _ = synchronized_step(p, v, np.array([0.126, 0.263]), DT, A, V)
        x_max = max(x_max, float(p[0]))
    print(f"  moved-target test case (+x at 1.2 m/s, target (0.126, 0.263) m): at rest on it after {case_ticks} ms, "
          f"x {100 * (x_max - 0.126):.1f} cm past its coordinate on the way")
    rest = 0.0
    for _ in range(100):
        h = rng.choice([0.0, math.pi]) + rng.uniform(-0.3, 0.3)
        target = rng.uniform(0.05, 0.9) * np.array([math.cos(h), math.sin(h)])
        rest = max(rest, _per_axis(np.zeros(2), np.zeros(2), target, rng.uniform(3, 24), rng.uniform(0.8, 2.4))[1])
    print(f"  velocity step not in the acceleration: {v_case:.1g} m/s in the moved-target test case; "
          f"up to {rest:.1g} m/s from rest (100 targets within 0.3 rad of the x axis, 3-24 m/s^2)")

    shares, rising = np.linspace(0.02, 1.0, 50), 0
    for _ in range(1000):
        g, v = rng.uniform(-0.5, 0.5), rng.uniform(-2.0, 2.0)
        times = [_axis_rest_time(g, v, A * c, V * c) for c in shares if c >= _axis_min_share(g, v, A, V)]
        rising += any(b > a + 1e-9 for a, b in zip(times, times[1:]))   # time rises with the share
    above, grid = [], np.linspace(0.0, 0.5 * math.pi, 2001)
    for _ in range(1000):
        g, v = tuple(rng.uniform(-0.5, 0.5, 2)), tuple(rng.uniform(-1.5, 1.5, 2))
        best = min(split_time(g, v, A, V, t) for t in grid)
        above.append(synchronized_split(g, v, A, V)[2] - best)
    above = np.array(above)
    print(f"  one axis's time rises with its share above its least share in {100 * rising / 1000:.0f} % of 1000 "
          f"states (|v| <= 2 m/s); the split's time up to {1000 * above.max():.0f} ms above the best of 2001 shares "
          f"(1000 states; more than 10 ms above in {100 * np.mean(above > 0.01):.0f} %)")

    late, off, past, snap = [], 0.0, 0.0, 0.0
    for _ in range(300):
        h, d = rng.uniform(-math.pi, math.pi), rng.uniform(0.05, 0.9)
        a, vm = rng.uniform(3, 24), rng.uniform(0.8, 2.4)
        target, u = d * np.array([math.cos(h), math.sin(h)]), np.array([math.cos(h), math.sin(h)])
        p, v, arrived = np.zeros(2), np.zeros(2), 3000
        for k in range(3000):
            p2, v2, _, _ = synchronized_step(p, v, target, DT, a, vm)
            if np.array_equal(p2, target):
                snap = max(snap, float(np.max(np.abs(p + 0.5 * (v + v2) * DT - p2))))
            p, v = p2, v2
            off = max(off, abs(float(p @ np.array([-u[1], u[0]]))))
            past = max(past, float(p @ u) - d)
            if np.array_equal(p, target) and not v.any():
                arrived = k + 1
                break
        late.append(arrived * DT - bang_zero_bang_time(np.zeros(2), np.zeros(2), target, a, vm))
    print(f"  from rest (300 targets, any direction, 3-24 m/s^2): arrival {1000 * min(late):+.1f} to "
          f"{1000 * max(late):+.1f} ms of the continuous profile; up to {1000 * off:.2f} mm off the segment, "
          f"{1e6 * past:.0f} um past the target; position step onto the target up to {1e6 * snap:.1f} um")

    crossings, lateness = 0, 0.0
    for _ in range(1000):
        a, vm, d, v0 = rng.uniform(3, 24), rng.uniform(0.8, 2.4), rng.uniform(0.001, 0.9), rng.uniform(-2, 2)
        n, k = _continuous_curve_axis(d, v0, a, vm)
        crossings = max(crossings, n)
        lateness = max(lateness, k * DT - _axis_rest_time(d, v0, a, vm))
    print(f"  rejected: the continuous braking curve, snapped only at a stoppable speed (1000 one-axis states): "
          f"up to {crossings} crossings of the target, arriving up to {lateness:.2f} s after the predicted time")

    p, v, t = np.array([1.19, 0.09]), np.array([1.2, 0.0]), np.array([1.316, 0.356])
    per = min(timeit.repeat(lambda: synchronized_step(p, v, t, DT, A, V), number=3000, repeat=5)) / 3000
    single = min(timeit.repeat(lambda: (bang_zero_bang_step(p, v, t, DT, A, V), bang_zero_bang_time(p, v, t, A, V)),
                               number=3000, repeat=5)) / 3000
    print(f"  cost a call: per axis {1e6 * per:.1f} us, single vector (step and time) {1e6 * single:.1f} us")


if __name__ == "__main__":
    main()
