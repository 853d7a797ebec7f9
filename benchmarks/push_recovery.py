"""Push-recovery envelope while balancing on one leg (issue: balancing push recovery, Sec. 5.1).

For each push direction (forward, 30 and 60 degrees toward the lifted leg, and sideways
toward it) and pulse length (0.05 s, 0.1 s), bisects the largest impulse the controller
recovers from -- the robot is still up 2 s after the push, standing in double support or
still balancing -- and prints it beside the 3D-LIPM's own 1-step bound m omega0 d_1, with
d_1 = r_max + l_max exp(-omega0 t_s) from the capture-region parameters and the minimum swing
time: how close the controller gets to its model's limit. Cases run in parallel processes.

    python benchmarks/push_recovery.py [--workers 2] [--iterations 6] [--high 80]
"""

import argparse
import math
import pathlib
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not


DIRECTIONS = {"forward": 0.0, "30 deg toward lifted leg": -30.0, "60 deg toward lifted leg": -60.0,
              "sideways toward lifted leg": -90.0}
DURATIONS = (0.05, 0.1)
SCENARIO = ROOT / "diagrams" / "balance_push.yaml"


def recovers(angle_deg: float, duration: float, impulse: float) -> bool:
    """One simulation: True if the robot is up 2 s after the push."""
    from m2v2.experiments.runner import run_scenario
    from m2v2.experiments.scenario import load_scenario
    start = load_scenario(SCENARIO).pushes[0].start
    a = math.radians(angle_deg)
    scenario = load_scenario(SCENARIO, data=[
        f"pushes: [{{start: {start}, duration: {duration}, impulse: {impulse}, "
        f"direction: [{math.cos(a)}, {math.sin(a)}, 0.0]}}]",
        f"duration: {start + duration + 2.0}"])
    return run_scenario(scenario, plots=False).stood


def bisect(case: tuple[str, float, float, int, float]) -> tuple[str, float, float, float]:
    """(name, duration, largest recovered impulse, wall seconds) for one direction and pulse."""
    name, angle, duration, iterations, high = case
    start = time.perf_counter()
    lo, hi = 0.0, high
    if recovers(angle, duration, hi):
        return name, duration, math.inf, time.perf_counter() - start
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if recovers(angle, duration, mid):
            lo = mid
        else:
            hi = mid
    return name, duration, lo, time.perf_counter() - start


def lipm_bound() -> tuple[float, dict]:
    """m omega0 d_1 [N s] from the model's own parameters, and those parameters."""
    from m2v2.capturability.n_step import capture_radius
    from m2v2.capturability.capture_region import omega0_of
    from m2v2.model import nominal_com_height
    from m2v2.experiments.scenario import load_scenario
    from m2v2.control.support_geometry import controller_plant
    scenario = load_scenario(SCENARIO)
    p = scenario.controller.capture_region
    plant = controller_plant()
    z0 = p.z0 if p.z0 is not None else nominal_com_height(
        plant, plant.GetModelInstanceByName("m2v2"), scenario.initial.posture)
    w = omega0_of(z0)
    t_s = scenario.controller.balance.min_swing_time
    d1 = capture_radius(1, p.r_max, p.l_max, w, t_s)
    m = plant.CalcTotalMass(plant.CreateDefaultContext())
    return m * w * d1, {"m": m, "omega0": w, "r_max": p.r_max, "l_max": p.l_max, "t_s": t_s, "d1": d1}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=6, help="bisection steps (resolution high / 2^n)")
    parser.add_argument("--high", type=float, default=80.0, help="upper end of the search [N s]")
    args = parser.parse_args()
    bound, model = lipm_bound()
    cases = [(name, angle, d, args.iterations, args.high) for name, angle in DIRECTIONS.items() for d in DURATIONS]
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(bisect, cases))
    res = args.high / 2 ** args.iterations
    print(f"push recovery on one leg ({SCENARIO.relative_to(ROOT)}), bisection resolution {res:.2f} N s")
    print(f"3D-LIPM 1-step bound m*omega0*d_1 = {bound:.1f} N s  (m = {model['m']:.3f} kg, "
          f"omega0 = {model['omega0']:.3f} 1/s, r_max = {model['r_max']:.3f} m, l_max = {model['l_max']:.2f} m, "
          f"t_s = {model['t_s']:.2f} s, d_1 = {model['d1']:.3f} m)")
    print(f"{'direction':<30} {'pulse':>7} {'largest recovered':>18} {'of bound':>9} {'wall':>7}")
    for name, duration, impulse, wall in results:
        print(f"{name:<30} {duration:>6.2f}s {impulse:>15.1f} Ns {impulse / bound:>8.0%} {wall:>6.0f}s")


if __name__ == "__main__":
    main()
