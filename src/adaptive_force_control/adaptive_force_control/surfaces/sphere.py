"""A sphere pressed from outside, with a chart regular over its upper hemisphere: eqs. (2), (4)."""

from __future__ import annotations

import math

import numpy as np

from adaptive_force_control.surfaces.spatial import SpatialSurface, orthonormal_frame, positive_length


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
        super().__init__(center, frame, orientation_count, "center")

    def local_coordinates(self, d: np.ndarray) -> np.ndarray:
        height, along_a, along_b = d.tolist()
        return np.array(
            [
                math.sqrt(height * height + along_a * along_a + along_b * along_b) - self.radius,
                self.radius * math.atan2(along_a, height),
                self.radius * math.atan2(along_b, height),
            ]
        )

    def local_jacobian(self, d: np.ndarray) -> np.ndarray:
        height, along_a, along_b = d.tolist()
        distance = math.sqrt(height * height + along_a * along_a + along_b * along_b)
        ka = self.radius / (height * height + along_a * along_a)
        kb = self.radius / (height * height + along_b * along_b)
        return np.array(
            [
                [height / distance, along_a / distance, along_b / distance],
                [-ka * along_a, ka * height, 0.0],
                [-kb * along_b, 0.0, kb * height],
            ]
        )

    def local_jacobian_dot(self, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
        height, along_a, along_b = d.tolist()
        height_dot, along_a_dot, along_b_dot = dd.tolist()
        distance = math.sqrt(height * height + along_a * along_a + along_b * along_b)
        distance_dot = (height * height_dot + along_a * along_a_dot + along_b * along_b_dot) / distance
        sa = height * height + along_a * along_a
        sb = height * height + along_b * along_b
        ka, kb = self.radius / sa, self.radius / sb
        ka_dot = -2.0 * ka * (height * height_dot + along_a * along_a_dot) / sa
        kb_dot = -2.0 * kb * (height * height_dot + along_b * along_b_dot) / sb
        unit_dot = (dd - d * (distance_dot / distance)) / distance
        return np.array(
            [
                unit_dot.tolist(),
                [-ka_dot * along_a - ka * along_a_dot, ka_dot * height + ka * height_dot, 0.0],
                [-kb_dot * along_b - kb * along_b_dot, 0.0, kb_dot * height + kb * height_dot],
            ]
        )

    def local_point(self, surface_coordinates: np.ndarray) -> np.ndarray:
        u, v = (surface_coordinates / self.radius).tolist()
        direction = np.array([math.cos(u) * math.cos(v), math.sin(u) * math.cos(v), math.cos(u) * math.sin(v)])
        return self.radius * direction / np.linalg.norm(direction)

    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The open upper hemisphere: both tilt angles in (-pi/2, pi/2)."""
        half = 0.5 * math.pi * self.radius
        return np.full(2, -half), np.full(2, half)
