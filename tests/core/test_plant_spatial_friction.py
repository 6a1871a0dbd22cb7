"""2-D Coulomb friction of the rigid plant (plants/rigid_plant.py) against Coulomb's law in closed form.

A point mass m whose joints are its Cartesian coordinates (x = q, J = I, M = m I, no
gravity) is pressed onto the plane z = 0 with a constant force P, so lambda = -P and the
sliding friction -mu P v/|v| decelerates it at mu P / m along a straight line.
"""

import math

import numpy as np
import pytest

from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.rigid_plant import ConstrainedPlant
from adaptive_force_control.surfaces.plane import Plane

MASS = 2.0
PRESS = 20.0
MU = 0.3
SAMPLE_TIME = 0.005


class PointMass(RobotModel):
    """Three prismatic joints along x, y, z: x = q, M = m I (beta = [m]), no gravity."""

    dof = 3
    parameter_count = 1
    parameter_names = ("m",)
    position_dimension = 3

    def inertia_basis(self, q):
        return np.eye(3)[None]

    def coriolis_basis(self, q, qd):
        return np.zeros((1, 3, 3))

    def gravity_basis(self, q):
        return np.zeros((1, 3))

    def forward_kinematics(self, q):
        return np.array(q, dtype=float)

    def jacobian(self, q):
        return np.eye(3)

    def jacobian_dot(self, q, qd):
        return np.zeros((3, 3))

    def tool_rotation(self, q):
        return np.eye(3)

    def inverse_kinematics(self, x, branch):
        return np.array(x, dtype=float)


def table_plant(velocity, push=(0.0, 0.0)):
    """The point mass on z = 0, pressed down by PRESS and pushed along the table by ``push``."""
    torque = np.array([push[0], push[1], -PRESS])
    return ConstrainedPlant(
        PointMass(),
        Plane(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 0),
        np.array([MASS]),
        np.array([MU]),
        SAMPLE_TIME,
        4,
        position=np.zeros(3),
        velocity=np.array([velocity[0], velocity[1], 0.0]),
        initial_torque=torque,
    )


def test_diagonal_sliding_decelerates_along_a_straight_line_and_stops_where_coulomb_says():
    speed = 0.5
    direction = np.array([1.0, 2.0]) / math.sqrt(5.0)
    plant = table_plant(speed * direction)
    deceleration = MU * PRESS / MASS
    stop_time = speed / deceleration
    for _ in range(int(0.8 * stop_time / SAMPLE_TIME)):
        measured = plant.measure()
        t = measured.time
        expected_speed = speed - deceleration * t
        np.testing.assert_allclose(measured.velocity[:2], expected_speed * direction, atol=1e-9)
        distance = speed * t - 0.5 * deceleration * t * t
        np.testing.assert_allclose(measured.position[:2], distance * direction, atol=1e-9)
        # the robot drags the table along its velocity with mu |lambda|; lambda = -P
        np.testing.assert_allclose(measured.normal_force, [-PRESS], atol=1e-9)
        np.testing.assert_allclose(measured.contact_force[:2], MU * PRESS * direction, atol=1e-9)
        plant.step(plant.torque)
    for _ in range(int(0.4 * stop_time / SAMPLE_TIME)):
        plant.step(plant.torque)
    assert plant.reversals and abs(plant.reversals[0] - stop_time) <= SAMPLE_TIME / 4
    stop_distance = speed * speed / (2.0 * deceleration)
    np.testing.assert_allclose(plant.q[:2], stop_distance * direction, atol=speed * SAMPLE_TIME / 4 * 0.05)
    np.testing.assert_array_equal(plant.qd, np.zeros(3))
    np.testing.assert_allclose(plant.measure().contact_force, [0.0, 0.0, -PRESS], atol=1e-9)


@pytest.mark.parametrize("share", [0.0, 0.5, 0.99])
def test_a_push_inside_the_cone_sticks(share):
    push = share * MU * PRESS * np.array([math.cos(0.7), math.sin(0.7)])
    plant = table_plant((0.0, 0.0), push)
    for _ in range(40):
        plant.step(plant.torque)
    np.testing.assert_array_equal(plant.qd, np.zeros(3))
    np.testing.assert_allclose(plant.q, np.zeros(3), atol=1e-15)
    measured = plant.measure()
    np.testing.assert_allclose(measured.contact_force, [push[0], push[1], -PRESS], atol=1e-9)
    np.testing.assert_allclose(measured.normal_force, [-PRESS], atol=1e-9)


def test_a_push_outside_the_cone_slides_off_along_it():
    direction = np.array([math.cos(-2.0), math.sin(-2.0)])
    push = 1.5 * MU * PRESS * direction
    plant = table_plant((0.0, 0.0), push)
    acceleration = (1.5 - 1.0) * MU * PRESS / MASS
    for _ in range(20):
        plant.step(plant.torque)
    t = plant.time
    np.testing.assert_allclose(plant.qd[:2], acceleration * t * direction, atol=1e-9)
    np.testing.assert_allclose(plant.q[:2], 0.5 * acceleration * t * t * direction, atol=1e-9)
    np.testing.assert_allclose(plant.measure().contact_force[:2], MU * PRESS * direction, atol=1e-9)


def test_a_push_turning_across_the_motion_bends_the_path_and_dissipates_mu_p_v():
    """Work-energy: d/dt(1/2 m v^2) = F_push . v - mu P |v| along any curved 2-D path."""
    plant = table_plant((0.4, 0.0), (0.0, 0.8 * MU * PRESS))
    energy = 0.5 * MASS * 0.16
    work = 0.0
    for _ in range(40):
        before = plant.qd[:2].copy()
        plant.step(plant.torque)
        after = plant.qd[:2]
        mean_velocity = 0.5 * (before + after)
        work += SAMPLE_TIME * (plant.torque[:2] @ mean_velocity - MU * PRESS * np.linalg.norm(mean_velocity))
    assert plant.qd[1] > 0.0 and plant.q[1] > 0.0  # the path bends towards the push
    new_energy = 0.5 * MASS * float(plant.qd[:2] @ plant.qd[:2])
    assert abs(new_energy - (energy + work)) < 1e-3 * energy
