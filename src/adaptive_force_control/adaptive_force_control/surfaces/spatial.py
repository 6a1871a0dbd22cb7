"""One constraint on the tool point p in space, eq. (2), with the tool orientation passed through.

x = [p; theta], p in R^3 and theta the 0 or 3 roll-pitch-yaw angles of the tool relative to
its reference orientation. The task coordinates (4) are r = [phi(p); psi_1(p); psi_2(p); theta]:
the surface fixes one position coordinate and leaves two to move along it, and the
orientation is controlled directly. Each surface is written in its own orthonormal frame,
d = E (p - o) with E's rows the frame axes, so J_x of (6) is block diagonal,
[[dr_pos/dd E, 0], [0, I]].
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np

from adaptive_force_control.surfaces.surface import ConstraintSurface

#: a frame's second direction closer than this (relative) to the first counts as parallel to it
PARALLEL_TOLERANCE = 1e-9
#: chart domain of the roll, pitch and yaw coordinates: pitch stops at the rpy singularity
ORIENTATION_LOWER = np.array([-math.pi, -0.5 * math.pi, -math.pi])
ORIENTATION_UPPER = np.array([math.pi, 0.5 * math.pi, math.pi])


def finite_vector(value: np.ndarray, name: str) -> np.ndarray:
    """``value`` as a finite 3-vector of floats; ValueError otherwise."""
    vector = np.array(value, dtype=float)
    if vector.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector, got shape {vector.shape}")
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"{name} must be finite, got {vector.tolist()}")
    return vector


def positive_length(value: float, name: str) -> float:
    """``value`` as a finite positive float; ValueError otherwise."""
    length = float(value)
    if not math.isfinite(length) or length <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {value}")
    return length


def checked_orientation_count(value: int) -> int:
    """The number of orientation coordinates, 0 (position only) or 3 (roll, pitch, yaw)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value not in (0, 3):
        raise ValueError(f"orientation_count must be 0 or 3, got {value!r}")
    return int(value)


def orthonormal_frame(primary: np.ndarray, secondary: np.ndarray, names: tuple[str, str]) -> np.ndarray:
    """Rows e1 = primary / |primary|, e2 = secondary made orthogonal to e1 and normalised, e3 = e1 x e2.

    ValueError when either vector is zero or not finite, or secondary is parallel to primary.
    """
    first = finite_vector(primary, names[0])
    second = finite_vector(secondary, names[1])
    first_length = float(np.linalg.norm(first))
    second_length = float(np.linalg.norm(second))
    if first_length == 0.0:
        raise ValueError(f"{names[0]} must not be zero")
    if second_length == 0.0:
        raise ValueError(f"{names[1]} must not be zero")
    first = first / first_length
    second = second - (second @ first) * first
    residual = float(np.linalg.norm(second))
    if residual <= PARALLEL_TOLERANCE * second_length:
        raise ValueError(f"{names[1]} must not be parallel to {names[0]}")
    second = second / residual
    return np.array([first, second, np.cross(first, second)])


class SpatialSurface(ConstraintSurface):
    """One surface phi(p) = 0 in space, its two motion coordinates, and theta passed through.

    Subclasses name their kind of surfaces.surface_kernels (which writes r_f, r_p and their
    derivatives in the local frame coordinates d = E (p - o)), their radius (0 for a plane)
    and their chart's domain.
    """

    position_dimension = 3
    constraint_count = 1

    def __init__(
        self, origin: np.ndarray, frame: np.ndarray, orientation_count: int, origin_name: str, radius: float = 0.0
    ):
        #: o, the local frame's origin in task-frame coordinates
        self.origin = finite_vector(origin, origin_name)
        #: rows: the local frame's axes in task-frame coordinates
        self.frame = frame
        self.orientation_count = checked_orientation_count(orientation_count)
        self.dimension = 3 + self.orientation_count
        #: [orientation_count, o, E (row major), R], see surfaces.surface_kernels
        self.kernel_parameters = np.concatenate(
            [[float(self.orientation_count)], self.origin, np.ravel(self.frame), [float(radius)]]
        ).astype(np.float64)

    @abstractmethod
    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of [psi_1; psi_2], the domain of the surface chart."""

    def motion_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The surface chart's domain, then (-pi, pi) roll, (-pi/2, pi/2) pitch, (-pi, pi) yaw."""
        lower, upper = self.surface_limits()
        count = self.orientation_count
        return np.concatenate([lower, ORIENTATION_LOWER[:count]]), np.concatenate([upper, ORIENTATION_UPPER[:count]])
