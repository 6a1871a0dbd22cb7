"""A rigid payload (tool, gripped part) fixed to one link of a URDF robot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Payload:
    """Mass properties of a body rigidly attached to ``link``.

    ``center_of_mass`` is in the link's frame (m); ``inertia`` = (ixx, ixy, ixz, iyy, iyz, izz)
    about the centre of mass, along the link frame's axes (kg m^2), as in a URDF <inertial>.
    """

    link: str
    mass: float
    center_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not self.mass >= 0.0:
            raise ValueError(f"payload mass must be >= 0 kg, got {self.mass}")
        if len(self.center_of_mass) != 3 or len(self.inertia) != 6:
            raise ValueError("payload center_of_mass needs 3 entries and inertia 6 (ixx, ixy, ixz, iyy, iyz, izz)")
        if not np.all(np.isfinite(np.concatenate([self.center_of_mass, self.inertia]))):
            raise ValueError("payload center_of_mass and inertia must be finite")

    def inertia_matrix(self) -> np.ndarray:
        """The 3x3 rotational inertia about the centre of mass."""
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
