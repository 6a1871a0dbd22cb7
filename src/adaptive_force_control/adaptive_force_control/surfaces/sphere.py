"""A sphere pressed from outside, with a chart regular over its upper hemisphere: eqs. (2), (4)."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.surfaces.spatial import SpatialSurface, orthonormal_frame, positive_length
from adaptive_force_control.surfaces.surface_kernels import SPHERE


class Sphere(SpatialSurface):
    """The sphere |p - c| = R, pressed from outside (r_f = |p - c| - R > 0 off it).

    In the frame d = E (p - c) with rows [pole, a, b] (a the reference direction made
    orthogonal to the pole, b = pole x a) the motion coordinates are

        r_p = R [atan2(d_a, d_pole), atan2(d_b, d_pole)]

    two tilt angles from the pole, in metres of arc near it. (tan(u), tan(v)) is the central
    projection of the point onto the tangent plane at the pole, so the chart covers the open
    upper hemisphere (d_pole > 0) one to one with u, v in (-pi/2, pi/2); det J_x is
    proportional to d_pole, so J_x becomes singular at the hemisphere's edge (the equator).
    """

    kernel_kind = SPHERE

    def __init__(
        self,
        center: np.ndarray,
        radius: float,
        orientation_count: int,
        pole: np.ndarray = (0.0, 0.0, 1.0),
        reference_direction: np.ndarray = (1.0, 0.0, 0.0),
    ):
        self.radius = positive_length(radius, "radius")
        frame = orthonormal_frame(pole, reference_direction, ("pole", "reference_direction"))
        super().__init__(center, frame, orientation_count, "center", self.radius)

    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The open upper hemisphere: both tilt angles in (-pi/2, pi/2)."""
        half = 0.5 * math.pi * self.radius
        return np.full(2, -half), np.full(2, half)
