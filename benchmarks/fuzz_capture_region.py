"""Long fuzz of the capture-region numerics (issue: bad input never gives a silent wrong answer).

Runs the properties of tests/test_capture_region_fuzz.py (the plain functions, the helpers
and the CaptureRegionCalculator through its ports) with many more examples than the suite,
and prints how the examples came out: refused with a ValueError, an empty region, the ICP
inside the foot, a region, or (for the LeafSystem) an invalid estimate. Any other outcome (a
wrong region, another exception) stops the run with hypothesis's falsifying example and
exit status 1.

    python benchmarks/fuzz_capture_region.py [--examples 10000] [--seed 0]

Runnable from any working directory: the repository root is put on sys.path.
"""

import argparse
import collections
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "capturability"))

import test_capture_region_fuzz as fuzz  # noqa: E402 (found through the path above)
from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def run(name: str, prop, examples: int, rng_seed: int) -> collections.Counter:
    counts: collections.Counter = collections.Counter()
    configured = seed(rng_seed)(settings(max_examples=examples, deadline=None, database=None,
                                         suppress_health_check=list(HealthCheck))(prop(counts)))
    start = time.perf_counter()
    configured()
    elapsed = time.perf_counter() - start
    total = sum(counts.values())
    print(f"{name}: {total} examples in {elapsed:.1f} s")
    for outcome, n in sorted(counts.items()):
        print(f"  {outcome:<10} {n:7d}  ({100.0 * n / max(total, 1):5.1f} %)")
    return counts


def region_prop(counts):
    @given(fuzz.examples())
    def prop(ex):
        counts[fuzz.check_region(ex)] += 1
    return prop


def helpers_prop(counts):
    @given(fuzz.examples())
    def prop(ex):
        counts[fuzz.check_helpers(ex)] += 1
    return prop


def calculator_prop(counts):
    @given(fuzz.examples(), st.sampled_from([None, fuzz.NAN, fuzz.INF]), st.integers(0, 4))
    def prop(ex, poison, where):
        fuzz.poison(ex, poison, where)
        counts[fuzz.check_calculator(ex, fuzz.CALCULATOR)] += 1
    return prop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--examples", type=int, default=10_000, help="examples per property")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    # Hypothesis stops at the first failure (after shrinking) and raises it: exit status 1.
    run("capture_polygons + capture_region", region_prop, args.examples, args.seed)
    run("support_polygon + vertices_vector", helpers_prop, max(1, args.examples // 4), args.seed)
    run("CaptureRegionCalculator ports", calculator_prop, max(1, args.examples // 4), args.seed)
    print("no wrong answer found")


if __name__ == "__main__":
    main()
