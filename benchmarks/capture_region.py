"""Cost of one capture-region evaluation (issue: capture region, item 6; issue: real time).

Median over --repeats batches of the time per call of the full 1-step computation
(Algorithm 1 + offset + l_max disk) for one foot on flat ground and for twelve stepping
stones, as plain functions (arguments checked on every call) and through the
CaptureRegionCalculator's output port (with the cache defeated, so each call recomputes).

The first four rows are the ones tracked since the issue was opened (the port read is
`capturability_margin`). The next two are what a running diagram can cost more: reading
the `capture_region` port as well (the shapely geometry is built only then), and a support
polygon that changes every tick (as when the estimated foot moves), which is validated
again. Then the one-leg hold (the ICP in the foot), and the walking task's region, C_P grown
by the step's sole at its yaw instead of the r_max disk (CaptureRegionParams.foot_offset).

    python benchmarks/capture_region.py [--calls 2000] [--repeats 7]

Each row is given per wall-clock second and per CPU second of this process.

Runnable from any working directory: the repository root is put on sys.path.
"""

import argparse
import pathlib
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))

import numpy as np
from pydrake.common.value import AbstractValue
from shapely.geometry import Polygon, box

from m2v2.capturability.capture_region import (
    CaptureRegionCalculator,
    CaptureRegionParams,
    capture_polygons,
    capture_region,
    omega0_of,
    step_sole,
)
from m2v2.capturability.geometry import unbounded_ground

FOOT = box(-0.07, -0.055, 0.15, 0.055)
REFERENCE = np.array([0.04, 0.0])
ICP = np.array([0.30, 0.12])
ICP_IN_FOOT = np.array([0.05, 0.01])
STONES = [box(x, y, x + 0.12, y + 0.12) for x in (-0.4, -0.15, 0.1, 0.35) for y in (-0.35, 0.05, 0.3)]


def per_call(fn, calls: int, repeats: int) -> tuple[float, float]:
    """Median microseconds per call: (wall clock, CPU time of this process). On a shared
    machine only the CPU figure compares versions."""
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(calls):
            fn()
        wall.append((time.perf_counter() - start) / calls * 1e6)
        cpu.append((time.process_time() - start_cpu) / calls * 1e6)
    return statistics.median(wall), statistics.median(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    p = CaptureRegionParams(z0=0.94)
    w = omega0_of(p.z0)
    window = (REFERENCE, p.l_max + p.r_max)
    ground = unbounded_ground(REFERENCE, p.l_max + p.r_max)

    def plain(A, icp=ICP, sole=None):
        return lambda: capture_region(capture_polygons(FOOT, icp, A, 0.25, w, p.r_max, p.l_max,
                                                       keep_within=window), REFERENCE, sole=sole)

    calc = CaptureRegionCalculator(p)
    context = calc.CreateDefaultContext()
    calc.GetInputPort("com").FixValue(context, [0.2, 0.08, p.z0])
    calc.GetInputPort("com_velocity").FixValue(context, [0.1 * w, 0.04 * w, 0.0])
    calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(FOOT))
    calc.GetInputPort("contact_reference_point").FixValue(context, REFERENCE)
    port = calc.GetOutputPort("capturability_margin")
    region_port = calc.GetOutputPort("capture_region")
    support_port = calc.GetInputPort("support_polygon")
    # Two copies of the foot a hair apart: alternating them is a new support polygon each tick.
    feet = [AbstractValue.Make(FOOT), AbstractValue.Make(Polygon(np.asarray(FOOT.exterior.coords) + 1e-12))]
    counter = [0]

    def system(stones, read_region=False, move_foot=False):
        if stones:
            calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make(STONES))

        def call():
            counter[0] += 1  # a new input value invalidates the cache: every call recomputes
            calc.GetInputPort("time_to_step").FixValue(context, [0.25 + 1e-12 * (counter[0] % 2)])
            if move_foot:
                support_port.FixValue(context, feet[counter[0] % 2])
            port.Eval(context)
            if read_region:
                region_port.Eval(context)
        return call

    rows = [("one foot, flat ground: functions", plain(ground)),
            ("one foot, flat ground: LeafSystem port", system(False)),
            ("twelve stepping stones: functions", plain(STONES)),
            ("twelve stepping stones: LeafSystem port", system(True)),
            ("one foot: port + capture_region geometry", None),
            ("one foot: port, support polygon moving", None),
            # The hold (one-leg balance): the region is the l_max disk cut to A, no bound.
            ("one foot, ICP in the foot: functions", plain(ground, ICP_IN_FOOT)),
            # The walking task's region (foot_offset "sole"): C_P grown by the step's sole.
            ("one foot, the step's sole: functions", plain(ground, sole=np.array(step_sole(0.1, 0.015)))),
            ("one foot, the step's sole: LeafSystem port", None)]
    print(f"capture region, median of {args.repeats} x {args.calls} calls: wall | CPU")
    for i, (label, fn) in enumerate(rows):
        if i == 4:  # the stepping stones stay connected otherwise
            calc = CaptureRegionCalculator(p)
            context = calc.CreateDefaultContext()
            for name, value in (("com", [0.2, 0.08, p.z0]), ("com_velocity", [0.1 * w, 0.04 * w, 0.0]),
                                ("contact_reference_point", REFERENCE)):
                calc.GetInputPort(name).FixValue(context, value)
            calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(FOOT))
            port, region_port = calc.GetOutputPort("capturability_margin"), calc.GetOutputPort("capture_region")
            support_port = calc.GetInputPort("support_polygon")
        if i == 8:
            calc = CaptureRegionCalculator(CaptureRegionParams(z0=p.z0, foot_offset="sole"), cop_inset=0.015)
            context = calc.CreateDefaultContext()
            for name, value in (("com", [0.2, 0.08, p.z0]), ("com_velocity", [0.1 * w, 0.04 * w, 0.0]),
                                ("contact_reference_point", REFERENCE), ("step_target", [0.3, 0.2, 0.1])):
                calc.GetInputPort(name).FixValue(context, value)
            calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(FOOT))
            port = calc.GetOutputPort("capturability_margin")
        if fn is None:
            fn = system(False, read_region=(i == 4), move_foot=(i == 5))
        wall, cpu = per_call(fn, args.calls, args.repeats)
        print(f"  {label:<42} {wall:7.1f} | {cpu:7.1f} us/call", flush=True)


if __name__ == "__main__":
    main()
