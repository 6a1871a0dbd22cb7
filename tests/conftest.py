"""Shared fixtures: the SCARA robot and semicircle surface of Section 4 of the paper."""

import numpy as np
import pytest

from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.surfaces.surface import Semicircle


@pytest.fixture
def scara():
    """l1 = 0.36 m, l2 = 0.24 m, base at x = -d = -0.5 m (eq. 40)."""
    return ScaraRobot((0.36, 0.24), (-0.5, 0.0))


@pytest.fixture
def semicircle():
    """R = 0.2 m (eq. 41)."""
    return Semicircle(0.2)


@pytest.fixture
def true_beta():
    """The robot's actual parameters, Section 4."""
    return np.array([0.363, 0.353, 3.694])
