"""A circular cylinder pressed from outside: eqs. (2), (4) with an angle and a height along the axis."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.surfaces.spatial import SpatialSurface, orthonormal_frame, positive_length


class Cylinder(SpatialSurface):
    """The cylinder at distance R from the axis through ``axis_point``, pressed from outside.

    In the frame d = E (p - o) with rows [axis, e1, e2] (e1 the reference direction made
    orthogonal to the axis, e2 = axis x e1):

        r_f = sqrt(d_1^2 + d_2^2) - R,   r_p = [R atan2(d_2, d_1), d_axis, theta],

    the arc length around the axis from the reference direction (right-handed about the
    axis) and the height along it; r_f, R phi and the height are mutually orthogonal. The
    chart is regular everywhere off the axis; the angle is cut at +-pi.
    """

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
        super().__init__(axis_point, frame, orientation_count, "axis_point")

    def local_coordinates(self, d: np.ndarray) -> np.ndarray:
        height, across_1, across_2 = d.tolist()
        return np.array(
            [math.hypot(across_1, across_2) - self.radius, self.radius * math.atan2(across_2, across_1), height]
        )

    def local_jacobian(self, d: np.ndarray) -> np.ndarray:
        _, across_1, across_2 = d.tolist()
        distance2 = across_1 * across_1 + across_2 * across_2
        distance = math.sqrt(distance2)
        k = self.radius / distance2
        return np.array(
            [
                [0.0, across_1 / distance, across_2 / distance],
                [0.0, -k * across_2, k * across_1],
                [1.0, 0.0, 0.0],
            ]
        )

    def local_jacobian_dot(self, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
        _, across_1, across_2 = d.tolist()
        _, across_1_dot, across_2_dot = dd.tolist()
        distance2 = across_1 * across_1 + across_2 * across_2
        distance = math.sqrt(distance2)
        radial_rate = across_1 * across_1_dot + across_2 * across_2_dot
        k = self.radius / distance2
        k_dot = -2.0 * k * radial_rate / distance2
        scale_dot = -radial_rate / (distance2 * distance)
        return np.array(
            [
                [0.0, across_1_dot / distance + scale_dot * across_1, across_2_dot / distance + scale_dot * across_2],
                [0.0, -k_dot * across_2 - k * across_2_dot, k_dot * across_1 + k * across_1_dot],
                [0.0, 0.0, 0.0],
            ]
        )

    def local_point(self, surface_coordinates: np.ndarray) -> np.ndarray:
        arc, height = surface_coordinates.tolist()
        angle = arc / self.radius
        return np.array([height, self.radius * math.cos(angle), self.radius * math.sin(angle)])

    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc length in (-pi R, pi R) (the atan2 cut), any height."""
        half_turn = math.pi * self.radius
        return np.array([-half_turn, -np.inf]), np.array([half_turn, np.inf])
