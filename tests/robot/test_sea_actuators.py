"""SeaActuators through its ports: bandwidth, saturation, force resolution."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Sine

from m2v2.robot.sea_actuators import SeaActuators, SeaParams


def _gain_at(frequency: float, params: SeaParams) -> float:
    """Steady-state amplitude ratio of joint 0 for a small sine command."""
    builder = DiagramBuilder()
    sea = builder.AddSystem(SeaActuators(params))
    amplitude = 1.0  # N m: well inside the limits
    sine = builder.AddSystem(Sine(amplitude * np.ones(12), frequency * 2 * math.pi * np.ones(12),
                                  np.zeros(12)))
    builder.Connect(sine.get_output_port(0), sea.get_input_port())
    log = LogVectorOutput(sea.get_output_port(), builder, params.period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    cycles = 12
    simulator.AdvanceTo(cycles / frequency)
    data = log.FindLog(simulator.get_context())
    t, y = data.sample_times(), data.data()[0]
    steady = t > (cycles / 2) / frequency
    return (y[steady].max() - y[steady].min()) / (2 * amplitude)


def test_minus_3db_frequency_is_40_hz_within_10_percent():
    params = SeaParams(quantize=False)
    freqs = np.array([20.0, 30.0, 35.0, 40.0, 45.0, 50.0, 60.0])
    gains_db = np.array([20 * math.log10(_gain_at(f, params)) for f in freqs])
    assert np.all(np.diff(gains_db) < 0), "a first-order lag's gain falls with frequency"
    f_3db = float(np.interp(-3.0, gains_db[::-1], freqs[::-1]))
    print(f"measured -3 dB frequency: {f_3db:.1f} Hz")
    assert f_3db == pytest.approx(40.0, rel=0.10)


def _settle(sea: SeaActuators, command: np.ndarray, seconds: float = 0.5) -> np.ndarray:
    context = sea.CreateDefaultContext()
    sea.get_input_port().FixValue(context, command)
    simulator = Simulator(sea, context)
    simulator.AdvanceTo(seconds)
    return sea.get_output_port().Eval(simulator.get_context())


def test_saturates_at_each_joints_torque_limit():
    params = SeaParams(quantize=False)
    out = _settle(SeaActuators(params), np.full(12, 1e4))
    assert np.allclose(out, params.torque_limits(), rtol=1e-6)
    out = _settle(SeaActuators(params), np.full(12, -1e4))
    assert np.allclose(out, -params.torque_limits(), rtol=1e-6)
    assert params.torque_limits()[3] == pytest.approx(1300 * 0.06)


def test_output_is_quantized_to_the_force_resolution():
    params = SeaParams(quantize=True)
    steps = params.torque_steps()
    assert steps[3] == pytest.approx(4.4 * 0.06)
    command = np.linspace(-7.3, 9.1, 12)
    out = _settle(SeaActuators(params), command)
    ratio = out / steps
    assert np.allclose(ratio, np.round(ratio), atol=1e-9)
    assert np.all(np.abs(out - command) <= steps / 2 + 1e-9)


def test_no_direct_feedthrough():
    assert not SeaActuators().HasAnyDirectFeedthrough()


@pytest.mark.parametrize("field,value", [("force_max", 0.0), ("force_max", -5.0),
                                         ("bandwidth", float("nan")), ("period", 0.0)])
def test_bad_parameters_name_the_field(field, value):
    params = SeaParams(**{field: value})
    with pytest.raises(ValueError, match=field):
        SeaActuators(params)


def test_nonpositive_moment_arm_means_nonpositive_torque_limit():
    with pytest.raises(ValueError, match=r"moment_arms\[11\]: expected a number > 0"):
        SeaActuators(SeaParams(moment_arms=[0.05] * 11 + [0.0]))
