"""The robot's sensors (Sec. 3, Sec. 4): pelvis IMU and joint encoders, with noise models.

The IMU is Drake's Accelerometer and Gyroscope on the pelvis; the encoders read the plant's
joint positions and velocities. Noise is white Gaussian from Drake RandomSource blocks, so it
is seeded through the diagram's random context (Simulator reproducible per seed).
"""


from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    FirstOrderLowPassFilter,
    Gain,
    MatrixGain,
    RandomSource,
)
from pydrake.systems.sensors import Accelerometer, Gyroscope

from m2v2 import params as check
from m2v2.model import NUM_JOINTS, PELVIS, joint_position_indices, joint_velocity_indices
from m2v2.robot.plant import PlantHandles


@dataclass
class ImuParams:
    """Pelvis IMU noise (defaults near the MicroStrain 3DM-GX3-25 of Sec. 3 sampled at 1 kHz).

    gyro_noise [rad/s] and accel_noise [m/s^2]: per-sample standard deviation;
    gyro_bias [rad/s] and accel_bias [m/s^2]: constant bias in the sensor (pelvis) frame; the
    gyro default is the residual left after the usual standstill bias calibration.
    anti_alias_cutoff [Hz]: first-order analog low-pass before sampling (0: none). It matters
    on a continuous plant, whose stiff contacts ring far above the sampling rate: sampling that
    unfiltered aliases into a gyro drift the filter cannot remove.
    """

    gyro_noise: float = 0.01
    gyro_bias: list[float] = field(default_factory=lambda: [0.0005, -0.0005, 0.0003])
    accel_noise: float = 0.05
    accel_bias: list[float] = field(default_factory=lambda: [0.02, -0.02, 0.0])
    anti_alias_cutoff: float = 100.0


@dataclass
class EncoderParams:
    """Joint encoders. position_resolution [rad]: quantum (0: none); noise std per sample:
    position_noise [rad], velocity_noise [rad/s]."""

    position_resolution: float = 2.0e-4
    position_noise: float = 0.0
    velocity_noise: float = 0.02


@dataclass
class SensorParams:
    """All sensor settings. enabled=False turns every noise, bias and quantum off."""

    enabled: bool = True
    imu: ImuParams = field(default_factory=ImuParams)
    encoders: EncoderParams = field(default_factory=EncoderParams)

    def validate(self, where: str = "robot.sensors") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for name in ("gyro_noise", "accel_noise", "anti_alias_cutoff"):
            check.nonnegative(f"{where}.imu", name, getattr(self.imu, name))
        for name in ("gyro_bias", "accel_bias"):
            check.vector(f"{where}.imu", name, getattr(self.imu, name), 3)
        for name in ("position_resolution", "position_noise", "velocity_noise"):
            check.nonnegative(f"{where}.encoders", name, getattr(self.encoders, name))


def corrupt(signal: np.ndarray, noise: np.ndarray, sigma: np.ndarray, bias: np.ndarray,
            quantum: np.ndarray) -> np.ndarray:
    """signal + bias + sigma * noise, then rounded to `quantum` where quantum > 0."""
    y = signal + bias + sigma * noise
    safe = np.where(quantum > 0, quantum, 1.0)
    return np.where(quantum > 0, np.round(y / safe) * safe, y)


class SensorNoise(LeafSystem):
    """Adds bias and scaled white noise to a measurement and quantizes it.

    Inputs `signal` (n) and `noise` (n, unit Gaussian, e.g. from a RandomSource);
    output `measurement` (n) = corrupt(signal, noise, sigma, bias, quantum), same units.
    """

    def __init__(self, sigma, bias, quantum):
        super().__init__()
        self._sigma, self._bias, self._quantum = (np.asarray(a, dtype=float) for a in (sigma, bias, quantum))
        n = self._sigma.size
        # corrupt()'s masks, made once: which channels are quantized, and by what.
        self._rounded = self._quantum > 0
        self._any_rounded = bool(self._rounded.any())
        self._safe = np.where(self._rounded, self._quantum, 1.0)
        # The quantized channels as one slice where they are a contiguous block (the encoders:
        # the 12 positions): rounding them alone gives the same elements as np.where over all.
        i = np.flatnonzero(self._rounded)
        self._block = (slice(int(i[0]), int(i[-1]) + 1) if i.size and np.all(np.diff(i) == 1) else None)
        if self._block is not None:
            self._block_quantum = self._quantum[self._block].copy()
        self._signal = self.DeclareVectorInputPort("signal", n)
        self._noise = self.DeclareVectorInputPort("noise", n)
        self.DeclareVectorOutputPort("measurement", n, self._calc, {self.all_input_ports_ticket()})

    def _calc(self, context, output: BasicVector):
        y = self._signal.Eval(context) + self._bias + self._sigma * self._noise.Eval(context)
        if self._block is not None:   # the same arithmetic as corrupt() (np.round to 0 decimals is np.rint)
            q = self._block_quantum
            y[self._block] = np.rint(y[self._block] / q) * q
        elif self._any_rounded:
            y = np.where(self._rounded, np.round(y / self._safe) * self._safe, y)
        output.SetFromVector(y)


@dataclass
class SensorPorts:
    """Output ports of the sensor half of the diagram, all in the pelvis (IMU) frame or joint order.

    gyro: pelvis angular velocity [rad/s] in pelvis frame; accel: proper acceleration
    (a - g) [m/s^2] in pelvis frame; joint_state: [q (12) rad; v (12) rad/s].
    """

    gyro: OutputPort
    accel: OutputPort
    joint_state: OutputPort


def add_sensors(builder: DiagramBuilder, handles: PlantHandles, params: SensorParams,
                period: float) -> SensorPorts:
    """Adds the pelvis IMU and joint encoders, with their noise, and returns their ports.

    period [s]: noise sampling period (the controller's period: one fresh sample per tick).
    """
    params.validate()
    plant = handles.plant
    pelvis = plant.GetBodyByName(PELVIS, handles.instance)
    gravity = plant.gravity_field().gravity_vector()
    accel = builder.AddNamedSystem("accelerometer", Accelerometer(pelvis, RigidTransform(), gravity))
    gyro = builder.AddNamedSystem("gyroscope", Gyroscope(pelvis, RigidTransform()))
    for sensor in (accel, gyro):
        builder.Connect(plant.get_body_poses_output_port(), sensor.get_body_poses_input_port())
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        sensor.get_body_velocities_input_port())
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    accel.get_body_accelerations_input_port())

    on = 1.0 if params.enabled else 0.0
    imu, enc = params.imu, params.encoders
    gyro_signal = gyro.get_measurement_output_port()
    accel_signal = accel.get_measurement_output_port()
    if imu.anti_alias_cutoff > 0 and plant.time_step() == 0:
        # A discrete plant has no content above its own sampling rate to alias.
        tau = 1.0 / (2 * np.pi * imu.anti_alias_cutoff)
        filters = []
        for name, port in (("gyro_anti_alias", gyro_signal), ("accel_anti_alias", accel_signal)):
            f = builder.AddNamedSystem(name, FirstOrderLowPassFilter(tau, 3))
            builder.Connect(port, f.get_input_port())
            filters.append(f.get_output_port())
        gyro_signal, accel_signal = filters
    gyro_out = _add_noise(builder, "gyro_noise", gyro_signal,
                          on * imu.gyro_noise * np.ones(3), on * np.asarray(imu.gyro_bias),
                          np.zeros(3), period)
    accel_out = _add_noise(builder, "accel_noise", accel_signal,
                           on * imu.accel_noise * np.ones(3), on * np.asarray(imu.accel_bias),
                           np.zeros(3), period)

    nx = plant.num_multibody_states()
    select = np.zeros((2 * NUM_JOINTS, nx))
    select[np.arange(NUM_JOINTS), joint_position_indices(plant, handles.instance)] = 1.0
    select[NUM_JOINTS + np.arange(NUM_JOINTS),
           plant.num_positions() + joint_velocity_indices(plant, handles.instance)] = 1.0
    joints = builder.AddNamedSystem("joint_selector", MatrixGain(select))
    builder.Connect(plant.get_state_output_port(), joints.get_input_port())
    sigma = np.concatenate([enc.position_noise * np.ones(NUM_JOINTS), enc.velocity_noise * np.ones(NUM_JOINTS)])
    quantum = np.concatenate([enc.position_resolution * np.ones(NUM_JOINTS), np.zeros(NUM_JOINTS)])
    enc_out = _add_noise(builder, "encoder_noise", joints.get_output_port(), on * sigma,
                         np.zeros(2 * NUM_JOINTS), on * quantum, period)
    return SensorPorts(gyro=gyro_out, accel=accel_out, joint_state=enc_out)


def _add_noise(builder, name, signal_port, sigma, bias, quantum, period) -> OutputPort:
    """signal + bias + sigma * noise (then quantized) with fresh Gaussian noise every period.

    Without a quantum (the IMU) that is Drake's C++ Adder(signal, bias, Gain(sigma) noise),
    summed in the same order as corrupt(), so bit-identical and with no Python per tick;
    rounding to a quantum (the encoders) needs the SensorNoise LeafSystem.
    """
    n = sigma.size
    source = builder.AddNamedSystem(f"{name}_source",
                                    RandomSource(RandomDistribution.kGaussian, n, period))
    if np.any(quantum > 0):
        noise = builder.AddNamedSystem(name, SensorNoise(sigma, bias, quantum))
        builder.Connect(signal_port, noise.get_input_port(0))
        builder.Connect(source.get_output_port(0), noise.get_input_port(1))
        return noise.get_output_port(0)
    total = builder.AddNamedSystem(name, Adder(3, n))
    offset = builder.AddNamedSystem(f"{name}_bias", ConstantVectorSource(np.asarray(bias, dtype=float)))
    scale = builder.AddNamedSystem(f"{name}_scale", Gain(np.asarray(sigma, dtype=float)))
    builder.Connect(source.get_output_port(0), scale.get_input_port())
    builder.Connect(signal_port, total.get_input_port(0))
    builder.Connect(offset.get_output_port(), total.get_input_port(1))
    builder.Connect(scale.get_output_port(), total.get_input_port(2))
    return total.get_output_port()
