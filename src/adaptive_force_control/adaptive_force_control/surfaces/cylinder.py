"""A circular cylinder pressed from outside: eqs. (2), (4) with an angle and a height along the axis."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.surfaces.spatial import SpatialSurface, orthonormal_frame, positive_length
from adaptive_force_control.surfaces.surface_kernels import CYLINDER


class Cylinder(SpatialSurface):
    """The cylinder at distance R from the axis through ``axis_point``, pressed from outside.

    In the frame d = E (p - o) with rows [axis, e1, e2] (e1 the reference direction made
    orthogonal to the axis, e2 = axis x e1):

        r_f = sqrt(d_1^2 + d_2^2) - R,   r_p = [R atan2(d_2, d_1), d_axis, theta],

    the arc length around the axis from the reference direction (right-handed about the
    axis) and the height along it; r_f, R phi and the height are mutually orthogonal. The
    chart is regular everywhere off the axis; the angle is cut at +-pi.
    """

    kernel_kind = CYLINDER

    def __init__(
        self,
        axis_point: np.ndarray,
        axis_direction: np.ndarray,
        radius: float,
        orientation_count: int,
        reference_direction: np.ndarray,
    ):
        self.radius = positive_length(radius, "radius")
        frame = orthonormal_frame(axis_direction, reference_direction, ("axis_direction", "reference_direction"))
        super().__init__(axis_point, frame, orientation_count, "axis_point", self.radius)

    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc length in (-pi R, pi R) (the atan2 cut), any height."""
        half_turn = math.pi * self.radius
        return np.array([-half_turn, -np.inf]), np.array([half_turn, np.inf])
