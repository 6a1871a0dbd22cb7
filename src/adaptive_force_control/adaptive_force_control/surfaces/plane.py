"""A plane in space of any pose: the flat case of eqs. (2) and (4)."""

from __future__ import annotations

import numpy as np

from adaptive_force_control.surfaces.spatial import SpatialSurface, orthonormal_frame
from adaptive_force_control.surfaces.surface_kernels import PLANE


class Plane(SpatialSurface):
    """The plane through ``point`` with unit normal n, pressed from the side n points to.

    r_f = n . (p - o), the signed distance (> 0 on the free side), and
    r_p = [t1 . (p - o), t2 . (p - o), theta], with t1 the first tangent made orthogonal to n
    and normalised and t2 = n x t1. Both r_f and r_p are affine in p, so J_x is constant.
    """

    kernel_kind = PLANE

    def __init__(self, point: np.ndarray, normal: np.ndarray, first_tangent: np.ndarray, orientation_count: int):
        frame = orthonormal_frame(normal, first_tangent, ("normal", "first_tangent"))
        super().__init__(point, frame, orientation_count, "point")

    @property
    def normal(self) -> np.ndarray:
        """Unit normal n, pointing to the free side."""
        return self.frame[0]

    def surface_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The whole plane: no bound on the in-plane coordinates."""
        return np.full(2, -np.inf), np.full(2, np.inf)
