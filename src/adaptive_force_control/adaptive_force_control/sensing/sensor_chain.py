"""A realistic sensor chain for the simulated plant: bias, noise, tare, delay and dropped messages.

Each sensor stream (the joint states, the wrist force sensor) is one ``SensorChannel``:
at sampling, the true values get a constant bias (less the tare offset) and Gaussian
noise; the reading then waits in a delay line of ``delay`` samples of that stream and
arrives stamped with its true sampling time (an honest stamp), unless it is dropped (an
independent draw per message). Everything random comes from one seed: the noise and the
drops of each stream have generators of their own, so that turning drops on does not
change the noise a run sees. With every setting off a channel is an exact pass-through.

The wrench is corrupted in the sensor frame (what ``sensor_frames.sensor_reading`` gives):
a sensor's bias is a property of the sensor and turns with the tool.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from adaptive_force_control.compiled import kernel


@kernel
def corrupted(values: np.ndarray, shift: np.ndarray, shifted: bool, noise_std: np.ndarray, normals: np.ndarray):
    """values (+ shift, the bias less the tare offset, if ``shifted``) (+ noise_std * normals, if there are normals)."""
    out = values.copy()
    if shifted:
        for i in range(out.shape[0]):
            out[i] = out[i] + shift[i]
    if normals.shape[0] > 0:
        for i in range(out.shape[0]):
            out[i] = out[i] + noise_std[i] * normals[i]
    return out


#: no noise draws (the channel is noise-free)
_NO_NORMALS = np.zeros(0)


@dataclass(slots=True)
class Reading:
    """One message of a stream: the stamp of its sampling, its (corrupted) values, and what the
    caller attached to it at sampling (e.g. the plant's true measurement, for logging)."""

    stamp: Any
    values: np.ndarray
    payload: Any = None


@dataclass
class _Sampled:
    reading: Reading
    dropped: bool


class SensorChannel:
    """One sensor stream: bias and noise at sampling, a tare offset, a delay line, drops."""

    def __init__(
        self,
        noise_std: np.ndarray,
        bias: np.ndarray,
        delay: int,
        drop_probability: float,
        noise_rng: np.random.Generator,
        drop_rng: np.random.Generator,
    ):
        self.noise_std = np.asarray(noise_std, dtype=float)
        self.bias = np.asarray(bias, dtype=float)
        if self.noise_std.shape != self.bias.shape or np.any(self.noise_std < 0.0):
            raise ValueError(f"noise std {self.noise_std} must be >= 0 and shaped like the bias {self.bias}")
        if delay < 0 or not 0.0 <= drop_probability < 1.0:
            raise ValueError(f"need delay >= 0 and a drop probability in [0, 1), got {delay}, {drop_probability}")
        self.delay = int(delay)
        self.drop_probability = float(drop_probability)
        self.noise_rng = noise_rng
        self.drop_rng = drop_rng
        self._set_offset(np.zeros_like(self.bias))
        self._noisy = bool(np.any(self.noise_std > 0.0))
        self._line: deque[_Sampled] = deque()
        self.dropped = 0  # messages lost so far
        zeros = np.zeros_like(self.bias)
        corrupted(zeros, zeros, True, zeros, zeros)  # its kernel loaded (or compiled) now, not at the first sample

    @property
    def enabled(self) -> bool:
        """Whether the channel changes anything (the tare counts once it has removed something)."""
        return self._noisy or self.delay > 0 or self.drop_probability > 0.0 or self._shifted

    def corrupt(self, values: np.ndarray) -> np.ndarray:
        """The reading of true ``values`` at sampling: + bias - tare offset + noise (unchanged when all off)."""
        if not (self._shifted or self._noisy):
            return values
        normals = self.noise_rng.standard_normal(values.shape) if self._noisy else _NO_NORMALS
        return corrupted(np.asarray(values, dtype=np.float64), self._shift, self._shifted, self.noise_std, normals)

    def sample(self, stamp: Any, values: np.ndarray, payload: Any = None) -> Reading | None:
        """Sample the true ``values`` at ``stamp``; the reading that arrives now (sampled ``delay``
        samples ago), or None when none does (the first ``delay`` samples, or a dropped message)."""
        dropped = self.drop_probability > 0.0 and bool(self.drop_rng.random() < self.drop_probability)
        self._line.append(_Sampled(Reading(stamp, self.corrupt(values), payload), dropped))
        if len(self._line) <= self.delay:
            return None
        arrived = self._line.popleft()
        if arrived.dropped:
            self.dropped += 1
            return None
        return arrived.reading

    def tare(self, true_values: np.ndarray) -> None:
        """Zero the sensor at the true ``true_values``: later readings are ``true - true_values + noise``.

        It takes the noise-free reading (bias included), as a tare averaged over many samples
        would; it removes the bias only if the true load was zero at that moment.
        """
        self._set_offset(self.bias + np.asarray(true_values, dtype=float))

    def _set_offset(self, offset: np.ndarray) -> None:
        """What a tare subtracts from now on, and the shift bias - offset every reading then gets."""
        self.offset = offset
        self._shift = self.bias - offset
        self._shifted = bool(self._shift.any())


@dataclass(frozen=True)
class SensingSettings:
    """The ``sensing.`` parameters of the plant (see scenario.PLANT_SCHEMA)."""

    seed: int = 0
    position_noise: float = 0.0  # rad, std of each q
    velocity_noise: float = 0.0  # rad/s, std of each dq/dt
    force_noise: float = 0.0  # N, std of each force component in the sensor frame
    position_bias: tuple[float, ...] = ()  # rad per joint (empty: none)
    force_bias: tuple[float, ...] = ()  # N in the sensor frame (empty: none)
    delay: int = 0  # samples of each stream
    joint_state_drop: float = 0.0  # probability that a joint-state message is lost
    wrench_drop: float = 0.0  # probability that a wrench message is lost
    tare_at_start: bool = False


class SensorChain:
    """The joint-state and wrench channels of one simulated robot, from one seed."""

    def __init__(self, settings: SensingSettings, joints: int, force_dimension: int):
        s = settings
        state_noise, state_drops, wrench_noise, wrench_drops = (
            np.random.default_rng(seed) for seed in np.random.SeedSequence(s.seed).spawn(4)
        )
        position_bias = np.asarray(s.position_bias or [0.0] * joints, dtype=float)
        force_bias = np.asarray(s.force_bias or [0.0] * force_dimension, dtype=float)
        if position_bias.shape != (joints,) or force_bias.shape != (force_dimension,):
            raise ValueError(
                f"position bias {position_bias.tolist()} needs {joints} values, force bias "
                f"{force_bias.tolist()} needs {force_dimension}"
            )
        self.settings = s
        self.joints = joints
        self.joint_states = SensorChannel(
            np.concatenate([np.full(joints, s.position_noise), np.full(joints, s.velocity_noise)]),
            np.concatenate([position_bias, np.zeros(joints)]),
            s.delay,
            s.joint_state_drop,
            state_noise,
            state_drops,
        )
        self.wrench = SensorChannel(
            np.full(force_dimension, s.force_noise), force_bias, s.delay, s.wrench_drop, wrench_noise, wrench_drops
        )

    @property
    def enabled(self) -> bool:
        return self.joint_states.enabled or self.wrench.enabled

    def sample_state(
        self, stamp: Any, position: np.ndarray, velocity: np.ndarray, payload: Any = None
    ) -> tuple[Any, np.ndarray, np.ndarray, Any] | None:
        """(stamp, q, dq/dt, payload) of the joint state that arrives now, or None."""
        if not self.joint_states.enabled:
            return stamp, position, velocity, payload
        reading = self.joint_states.sample(stamp, np.concatenate([position, velocity]), payload)
        if reading is None:
            return None
        return reading.stamp, reading.values[: self.joints], reading.values[self.joints :], reading.payload

    def sample_wrench(self, stamp: Any, force: np.ndarray) -> tuple[Any, np.ndarray] | None:
        """(stamp, sensor-frame force) of the wrench that arrives now, or None."""
        if not self.wrench.enabled:
            return stamp, force
        reading = self.wrench.sample(stamp, force)
        return None if reading is None else (reading.stamp, reading.values)

    def tare_wrench(self, true_reading: np.ndarray) -> str:
        """Tare the force sensor at its true (noise-free, unbiased) reading; a sentence saying how clean it was."""
        self.wrench.tare(true_reading)
        load = float(np.linalg.norm(true_reading))
        components = np.round(np.asarray(true_reading, dtype=float), 6).tolist()
        if load == 0.0:
            return "tared with the tool unloaded (true load 0 N): the bias is removed"
        return (
            f"tared under a true load of {load:.6g} N (sensor frame {components} N): that load now reads "
            "as zero, so later readings are off by it (the bias is removed only if the tool is unloaded)"
        )
