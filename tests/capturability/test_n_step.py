"""N-step capturability (Part 1, Sec. 6.2): the paper's numbers and the N-step regions."""

import math

import numpy as np
import pytest
from shapely.geometry import box

from m2v2.capturability.capture_region import capture_polygons, capture_region, omega0_of
from m2v2.capturability.n_step import (
    capture_radius,
    capture_radius_infinite,
    n_step_capture_region,
    step_ratio,
)

FOOT = box(-0.07, -0.055, 0.15, 0.055)
REF = np.array([0.04, 0.0])
R_MAX, L_MAX = math.hypot(0.11, 0.055), 0.55


def test_falling_time_constant_at_one_metre():
    assert 1.0 / omega0_of(1.0) == pytest.approx(0.32, abs=0.005)


def test_geometric_ratio_m2v2_and_human():
    """Sec. 6.2 (with the erratum exp(-sqrt(g/z0) dt)): 0.15 at 0.6 s, 0.4 at 0.3 s."""
    w = omega0_of(1.0)
    assert step_ratio(w, 0.6) == pytest.approx(0.15, abs=0.005)
    assert step_ratio(w, 0.3) == pytest.approx(0.4, abs=0.01)


def test_capture_radii_recursion_and_limit():
    w = omega0_of(1.0)
    d = [capture_radius(n, R_MAX, L_MAX, w, 0.6) for n in range(8)]
    assert d[0] == R_MAX
    assert d[1] == pytest.approx(L_MAX * step_ratio(w, 0.6) + R_MAX)
    gains = np.diff(d)
    assert np.allclose(gains[1:] / gains[:-1], step_ratio(w, 0.6))
    assert d[-1] < capture_radius_infinite(R_MAX, L_MAX, w, 0.6)
    assert d[-1] == pytest.approx(capture_radius_infinite(R_MAX, L_MAX, w, 0.6), rel=1e-4)


def test_second_step_adds_about_15_percent_of_the_first_steps_gain():
    """Sec. 6.2's '2-step region only ~15 % larger': the radius gained by allowing a second
    step is e^{-omega0 dt_s} ~ 0.15 of that gained by the first (z0 = 1 m, dt_s = 0.6 s, our
    r_max = 0.123 m and l_max = 0.55 m). In absolute terms d_2 / d_1 - 1 is smaller still."""
    w = omega0_of(1.0)
    d0, d1, d2 = (capture_radius(n, R_MAX, L_MAX, w, 0.6) for n in range(3))
    assert (d2 - d1) / (d1 - d0) == pytest.approx(0.15, abs=0.005)
    print(f"d0 = {d0:.4f} m, d1 = {d1:.4f} m, d2 = {d2:.4f} m, d2/d1 = {d2 / d1:.3f}")
    assert 1.0 < d2 / d1 < 1.15


def test_n_step_regions_nest_and_one_step_is_algorithm_1():
    w = omega0_of(0.97)
    icp = np.array([0.3, 0.1])
    A = [box(-3, -3, 3, 3)]
    cp = capture_polygons(FOOT, icp, A, 0.3, w, R_MAX, L_MAX)
    one = capture_region(cp, REF)
    regions = [n_step_capture_region(n, FOOT, icp, A, 0.3, w, R_MAX, L_MAX, 0.6, REF) for n in (1, 2, 3)]
    assert regions[0].symmetric_difference(one).area < 1e-12
    assert regions[0].area < regions[1].area < regions[2].area
    for small, big in zip(regions, regions[1:]):
        assert small.difference(big).area < 1e-9
    with pytest.raises(ValueError):
        n_step_capture_region(0, FOOT, icp, A, 0.3, w, R_MAX, L_MAX, 0.6, REF)


def _loop(n, r_max, l_max, omega0, step_time):
    d = r_max
    for _ in range(n):
        d = (d + l_max - r_max) * math.exp(-omega0 * step_time) + r_max
    return d


@pytest.mark.parametrize("omega0,step_time", [(3.2, 0.6), (3.2, 0.0), (3.2, 1e-12), (1e-3, 1e-3), (3.2, 40.0)])
def test_closed_form_capture_radius_matches_the_recursion(omega0, step_time):
    for n in range(25):
        assert capture_radius(n, R_MAX, L_MAX, omega0, step_time) == pytest.approx(
            _loop(n, R_MAX, L_MAX, omega0, step_time), rel=1e-12, abs=1e-15)


def test_capture_radius_for_many_steps_is_instant():
    import time
    start = time.perf_counter()
    d = capture_radius(10 ** 8, R_MAX, L_MAX, omega0_of(1.0), 0.6)
    assert time.perf_counter() - start < 0.01
    assert d == pytest.approx(capture_radius_infinite(R_MAX, L_MAX, omega0_of(1.0), 0.6), rel=1e-14)
    assert capture_radius(10 ** 8, R_MAX, L_MAX, 3.0, 0.0) == pytest.approx(R_MAX + L_MAX * 1e8)
    assert capture_radius_infinite(R_MAX, L_MAX, 3.0, 0.0) == math.inf


@pytest.mark.parametrize("args,name", [
    ((-1, R_MAX, L_MAX, 3.0, 0.6), "n"), ((1.5, R_MAX, L_MAX, 3.0, 0.6), "n"),
    ((True, R_MAX, L_MAX, 3.0, 0.6), "n"), ((2, -0.1, L_MAX, 3.0, 0.6), "r_max"),
    ((2, R_MAX, float("nan"), 3.0, 0.6), "l_max"), ((2, R_MAX, L_MAX, 0.0, 0.6), "omega0"),
    ((2, R_MAX, L_MAX, 3.0, -0.6), "step_time"), ((2, R_MAX, L_MAX, 3.0, float("inf")), "step_time"),
])
def test_capture_radius_names_the_bad_argument(args, name):
    with pytest.raises(ValueError, match=f"^{name}:"):
        capture_radius(*args)


def test_n_step_region_checks_its_arguments():
    w = omega0_of(0.97)
    with pytest.raises(ValueError, match="^n:"):
        n_step_capture_region(1.0, FOOT, np.array([0.3, 0.1]), [box(-3, -3, 3, 3)], 0.3, w, R_MAX, L_MAX, 0.6, REF)
    with pytest.raises(ValueError, match="^icp:"):
        n_step_capture_region(2, FOOT, np.array([np.nan, 0.1]), [box(-3, -3, 3, 3)], 0.3, w, R_MAX, L_MAX, 0.6, REF)
    with pytest.raises(ValueError, match="^step_time:"):
        n_step_capture_region(2, FOOT, np.array([0.3, 0.1]), [box(-3, -3, 3, 3)], 0.3, w, R_MAX, L_MAX, -1.0, REF)
