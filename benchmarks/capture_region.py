"""Cost of one capture-region evaluation (issue: capture region, item 6).

Median over --repeats batches of the time per call of the full 1-step computation
(Algorithm 1 + offset + l_max disk) for one foot on flat ground and for twelve stepping
stones, as plain functions and through the CaptureRegionCalculator's output port (with the
cache defeated, so each call recomputes).

    python benchmarks/capture_region.py [--calls 2000] [--repeats 7]
"""

import argparse
import statistics
import time

import numpy as np
from pydrake.common.value import AbstractValue
from shapely.geometry import box

from m2v2.capturability.capture_region import (CaptureRegionCalculator, CaptureRegionParams, capture_polygons,
                                 capture_region, omega0_of)
from m2v2.capturability.geometry import unbounded_ground

FOOT = box(-0.07, -0.055, 0.15, 0.055)
REFERENCE = np.array([0.04, 0.0])
ICP = np.array([0.30, 0.12])
STONES = [box(x, y, x + 0.12, y + 0.12) for x in (-0.4, -0.15, 0.1, 0.35) for y in (-0.35, 0.05, 0.3)]


def per_call(fn, calls: int, repeats: int) -> float:
    """Median microseconds per call."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    p = CaptureRegionParams(z0=0.94)
    w = omega0_of(p.z0)
    window = (REFERENCE, p.l_max + p.r_max)
    ground = unbounded_ground(REFERENCE, p.l_max + p.r_max)

    def plain(A):
        return lambda: capture_region(capture_polygons(FOOT, ICP, A, 0.25, w, p.r_max, p.l_max,
                                                       keep_within=window), REFERENCE)

    calc = CaptureRegionCalculator(p)
    context = calc.CreateDefaultContext()
    calc.GetInputPort("com").FixValue(context, [0.2, 0.08, p.z0])
    calc.GetInputPort("com_velocity").FixValue(context, [0.1 * w, 0.04 * w, 0.0])
    calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(FOOT))
    calc.GetInputPort("contact_reference_point").FixValue(context, REFERENCE)
    port = calc.GetOutputPort("capturability_margin")
    counter = [0]

    def system(stones):
        if stones:
            calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make(STONES))

        def call():
            counter[0] += 1  # a new input value invalidates the cache: every call recomputes
            calc.GetInputPort("time_to_step").FixValue(context, [0.25 + 1e-12 * (counter[0] % 2)])
            port.Eval(context)
        return call

    rows = [("one foot, flat ground: functions", per_call(plain(ground), args.calls, args.repeats)),
            ("one foot, flat ground: LeafSystem port", per_call(system(False), args.calls, args.repeats)),
            ("twelve stepping stones: functions", per_call(plain(STONES), args.calls, args.repeats)),
            ("twelve stepping stones: LeafSystem port", per_call(system(True), args.calls, args.repeats))]
    print(f"capture region, median of {args.repeats} x {args.calls} calls")
    for label, us in rows:
        print(f"  {label:<42} {us:7.1f} us/call")


if __name__ == "__main__":
    main()
