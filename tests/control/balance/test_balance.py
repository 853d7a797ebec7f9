"""Closed loop under the balance controller (Sec. 4.5): standing, a push absorbed without a
step, and one-leg balance on each leg; SEA model and sensor noise on, estimator in the loop."""

import numpy as np
import pytest

from m2v2.capturability.capture_region import omega0_of
from m2v2.control.gait import ControllerState
from m2v2.control.support_geometry import controller_plant
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario
from m2v2.model import Posture, Side, nominal_com_height

from conftest import DIAGRAMS, push


def test_stands_ten_seconds():
    result = run_scenario(load_scenario(DIAGRAMS / "stand.yaml"))
    assert result.stood and result.sim_time == pytest.approx(10.0)
    logs = result.logs
    late = logs.t("icp") > 2.0
    err = np.linalg.norm(logs["icp"][late] - logs["desired_icp"][late], axis=1)
    print(f"standing: ICP error max {err.max() * 1000:.1f} mm after 2 s")
    assert err.max() < 0.02
    assert np.all(logs["controller_state"][:, 0] == ControllerState.STOP_IN_DOUBLE_SUPPORT)


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, 1.0)], ids=["forward", "sideways"])
def test_ten_newton_second_push_absorbed_without_a_step(direction):
    """A 10 N s push at the hips: the ICP is back within 2 cm of the desired ICP within 1.5 s."""
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data=["duration: 3.0", push(1.0, 10.0, direction)])
    result = run_scenario(scenario)
    assert result.stood
    logs = result.logs
    t = logs.t("icp")
    err = np.linalg.norm(logs["icp"] - logs["desired_icp"], axis=1)
    assert err[(t > 1.0) & (t < 1.2)].max() > 0.04          # the push really moved the ICP
    back = t[(t > 1.0) & (err > 0.02)].max()
    print(f"{direction}: ICP back within 2 cm {back - 1.0:.2f} s after the push began")
    assert back < 2.5
    assert np.all(logs["legs_in_stance"] == 1.0)             # no step
    foot_motion = np.abs(logs["foot_reference_points"] - logs["foot_reference_points"][0]).max()
    assert foot_motion < 0.01


@pytest.mark.parametrize("side", ["left", "right"])
def test_balances_on_one_leg(side):
    """Transfer, lift the other foot, and stand on one leg for 10 s with the ICP in the foot;
    the measured CoP (force plate) tracks the desired CoP."""
    scenario = load_scenario(DIAGRAMS / "balance.yaml", data=[
        "duration: 13.0", f"controller: !BalanceController {{balance: {{balance_side: {side}}}}}"])
    result = run_scenario(scenario)
    assert result.stood
    logs = result.logs
    t = logs.t("icp")
    single = np.isin(logs["controller_state"][:, 0],
                     [ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING, ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING])
    assert single.any()
    t_lift = t[single][0]
    assert 13.0 - t_lift >= 10.0, f"lifted the foot only at {t_lift:.2f} s"
    stance = Side.from_name(side)
    assert np.all(logs["legs_in_stance"][single, stance] == 1.0)
    assert np.all(logs["legs_in_stance"][single, stance.other] == 0.0)
    # The lifted foot really is up, and the ICP stays inside the stance foot.
    feet = logs["foot_reference_points"].reshape(-1, 2, 3)
    settled = single & (t > t_lift + 0.5)
    assert feet[settled, stance.other, 2].min() > 0.03
    sole_x = feet[settled, stance, 0] - 0.04
    sole_y = feet[settled, stance, 1]
    icp = logs["icp"][settled]
    assert np.all((icp[:, 0] > sole_x - 0.07) & (icp[:, 0] < sole_x + 0.15))
    assert np.all(np.abs(icp[:, 1] - sole_y) < 0.055)
    cop_err = logs["measured_cop"][settled] - logs["desired_cop"][settled]
    rms = float(np.sqrt(np.mean(np.sum(cop_err ** 2, axis=1))))
    print(f"{side} leg: CoP tracking RMS {rms * 1000:.1f} mm over {settled.sum()} samples")
    assert rms < 0.02


def test_ground_truth_debug_switch_feeds_the_controller_the_true_state():
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data="{duration: 1.0, estimator: {use_ground_truth_state: true}}")
    result = run_scenario(scenario)
    assert result.stood
    logs = result.logs
    # The controller's ICP is now the true CoM's (Algorithm 1, line 1), exactly; the
    # estimator still runs and is logged beside it, but nothing reads it.
    plant = controller_plant()
    omega0 = omega0_of(nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), Posture()))
    truth_icp = logs["com_true"][:, :2] + logs["com_velocity_true"][:, :2] / omega0
    assert logs["icp"] == pytest.approx(truth_icp, abs=1e-12)
    assert not np.array_equal(logs["estimated_state"], logs["plant_state"])
