"""Spatial constraint surfaces (plane, sphere, cylinder), eqs. (2)-(6) and (16), against geometry.

Every surface is built in random poses, with and without the three orientation coordinates.
Derivatives are checked by central finite differences, the charts by round trips and by
moving along the normal, the friction directions against the velocity of point().
"""

import math

import numpy as np
import pytest

from adaptive_force_control.control import task_space
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.rigid_plant import ConstrainedPlant
from adaptive_force_control.surfaces.cylinder import Cylinder
from adaptive_force_control.surfaces.plane import Plane
from adaptive_force_control.surfaces.sphere import Sphere
from adaptive_force_control.surfaces.surface import Semicircle
from support.finite_differences import central_difference

POSE_COUNT = 10
STATES_PER_POSE = 10
KINDS = ("plane", "sphere", "cylinder")
ORIENTATION_COUNTS = (0, 3)


def random_unit(rng):
    vector = rng.normal(size=3)
    return vector / np.linalg.norm(vector)


def random_surface(kind, orientation_count, rng):
    """A surface of this kind in a random pose, and its size (radius, or 1 m for the plane)."""
    origin = rng.uniform(-1.0, 1.0, 3)
    if kind == "plane":
        return Plane(origin, rng.uniform(0.5, 2.0) * random_unit(rng), random_unit(rng), orientation_count), 1.0
    radius = rng.uniform(0.1, 0.5)
    if kind == "sphere":
        return Sphere(origin, radius, orientation_count, random_unit(rng), random_unit(rng)), radius
    return Cylinder(origin, random_unit(rng), radius, orientation_count, random_unit(rng)), radius


def random_motion(surface, size, rng):
    """r_p well inside the chart: tilts up to 0.6 of the sphere's hemisphere, angles up to 0.8 pi."""
    if isinstance(surface, Plane):
        position_part = rng.uniform(-0.5, 0.5, 2)
    elif isinstance(surface, Sphere):
        position_part = rng.uniform(-0.6, 0.6, 2) * 0.5 * math.pi * size
    else:
        position_part = np.array([rng.uniform(-0.8, 0.8) * math.pi * size, rng.uniform(-0.5, 0.5)])
    orientation = (
        rng.uniform(-1.0, 1.0, surface.orientation_count) * np.array([2.0, 1.2, 2.0])[: surface.orientation_count]
    )
    return np.concatenate([position_part, orientation])


def surface_cases(kind, orientation_count, seed):
    """(surface, size, r_p, x on the surface) over random poses and states."""
    rng = np.random.default_rng(seed)
    for _ in range(POSE_COUNT):
        surface, size = random_surface(kind, orientation_count, rng)
        for _ in range(STATES_PER_POSE):
            motion = random_motion(surface, size, rng)
            yield surface, size, motion, surface.point(motion), rng


def near_surface(x, size, rng):
    """x with its position moved off the surface by up to 0.2 of the surface's size per axis."""
    moved = x.copy()
    moved[:3] += rng.uniform(-0.2, 0.2, 3) * size
    return moved


def normal_of(surface, x):
    """Position part of D = dr_f/dx."""
    return surface.task_jacobian(x)[0, :3]


def random_slip(surface, rng):
    vector = rng.normal(size=surface.motion_count)
    return vector / np.linalg.norm(vector)


def contact_point_velocity(surface, motion, slip):
    """Velocity of the surface point when r_p moves along slip, from point() alone."""
    return central_difference(lambda m: surface.point(m)[:3], motion, slip)


every_surface = pytest.mark.parametrize(
    ("kind", "orientation_count"), [(k, c) for k in KINDS for c in ORIENTATION_COUNTS]
)


# ----------------------------------------------------------------------------- eqs. (4)-(6)
@every_surface
def test_dimensions_and_limits(kind, orientation_count):
    surface, _ = random_surface(kind, orientation_count, np.random.default_rng(1))
    assert (surface.dimension, surface.position_dimension, surface.constraint_count) == (3 + orientation_count, 3, 1)
    lower, upper = surface.motion_limits()
    assert lower.shape == upper.shape == (surface.motion_count,)
    assert np.all(lower < upper)
    if orientation_count:
        np.testing.assert_array_equal(lower[2:], [-math.pi, -0.5 * math.pi, -math.pi])
        np.testing.assert_array_equal(upper[2:], [math.pi, 0.5 * math.pi, math.pi])


@every_surface
def test_task_jacobian_matches_task_coordinates(kind, orientation_count):
    for surface, size, _, on_surface, rng in surface_cases(kind, orientation_count, 2):
        x = near_surface(on_surface, size, rng)
        numeric = np.column_stack(
            [central_difference(surface.task_coordinates, x, e) for e in np.eye(surface.dimension)]
        )
        np.testing.assert_allclose(surface.task_jacobian(x), numeric, rtol=0.0, atol=1e-7)


@every_surface
def test_task_jacobian_dot_matches_jacobian_along_a_path(kind, orientation_count):
    """x(t) = x0 + xd t + a t^2 / 2 passes x0 with velocity xd: dJ_x/dt(0) = J_x'(x0)[xd]."""
    for surface, size, _, on_surface, rng in surface_cases(kind, orientation_count, 3):
        x0 = near_surface(on_surface, size, rng)
        xd, acceleration = rng.uniform(-1.0, 1.0, (2, surface.dimension))

        def along_path(t, x0=x0, xd=xd, acceleration=acceleration, surface=surface):
            return surface.task_jacobian(x0 + xd * t + 0.5 * acceleration * t * t)

        numeric = central_difference(along_path, 0.0, 1.0)
        np.testing.assert_allclose(surface.task_jacobian_dot(x0, xd), numeric, rtol=0.0, atol=1e-6)


@every_surface
def test_point_lies_on_the_surface_and_round_trips(kind, orientation_count):
    for surface, _, motion, x, _ in surface_cases(kind, orientation_count, 4):
        r = surface.task_coordinates(x)
        assert abs(r[0]) <= 1e-12
        np.testing.assert_allclose(r[1:], motion, rtol=0.0, atol=1e-12)
        np.testing.assert_array_equal(x[3:], motion[2:])  # orientation passed through


@every_surface
def test_constraint_coordinate_is_the_signed_distance(kind, orientation_count):
    """|D| = 1, D points to the free side, and moving d along it changes r_f by d and nothing else."""
    for surface, size, motion, x, rng in surface_cases(kind, orientation_count, 5):
        normal = normal_of(surface, x)
        np.testing.assert_allclose(np.linalg.norm(normal), 1.0, rtol=1e-12)
        if isinstance(surface, Plane):
            np.testing.assert_allclose(normal, surface.normal, rtol=0.0, atol=1e-15)
        elif isinstance(surface, Sphere):
            np.testing.assert_allclose(normal, (x[:3] - surface.origin) / surface.radius, rtol=0.0, atol=1e-12)
        else:  # away from the axis, across it
            radial = x[:3] - surface.origin
            axis = surface.frame[0]
            radial -= (radial @ axis) * axis
            np.testing.assert_allclose(normal, radial / surface.radius, rtol=0.0, atol=1e-12)
        for distance in rng.uniform(-0.5, 0.5, 3) * size:
            moved = x.copy()
            moved[:3] += distance * normal
            np.testing.assert_allclose(
                surface.task_coordinates(moved), np.concatenate([[distance], motion]), rtol=0.0, atol=1e-12
            )


@pytest.mark.parametrize("orientation_count", ORIENTATION_COUNTS)
def test_identity_plane_gives_task_coordinates_equal_to_x(orientation_count):
    plane = Plane(np.zeros(3), [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], orientation_count)
    rng = np.random.default_rng(6)
    for _ in range(50):
        x = rng.uniform(-10.0, 10.0, plane.dimension)
        np.testing.assert_array_equal(plane.task_coordinates(x), x)
        np.testing.assert_array_equal(plane.task_jacobian(x), np.eye(plane.dimension))
        np.testing.assert_array_equal(plane.task_jacobian_dot(x, x), np.zeros((plane.dimension, plane.dimension)))
        np.testing.assert_array_equal(plane.point(x[1:]), np.concatenate([[0.0], x[1:]]))


def test_plane_motion_limits_are_unbounded_in_the_plane():
    lower, upper = Plane(np.zeros(3), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0).motion_limits()
    np.testing.assert_array_equal(lower, [-np.inf, -np.inf])
    np.testing.assert_array_equal(upper, [np.inf, np.inf])


# ------------------------------------------------------------------------------ eqs. (3), (16)
@every_surface
def test_friction_opposes_the_contact_point_velocity(kind, orientation_count):
    """W = -(unit velocity of the contact point), tangent to the surface, zero orientation rows."""
    for surface, size, motion, x, rng in surface_cases(kind, orientation_count, 7):
        slip = random_slip(surface, rng)
        directions = surface.friction_directions(x, slip)
        assert directions.shape == (surface.dimension, 1)
        velocity = contact_point_velocity(surface, motion, slip)
        np.testing.assert_allclose(directions[:3, 0], -velocity / np.linalg.norm(velocity), rtol=0.0, atol=1e-8)
        np.testing.assert_array_equal(directions[3:], 0.0)
        for point in (x, near_surface(x, size, rng)):  # unit and tangent, on and off the surface
            directions = surface.friction_directions(point, slip)
            np.testing.assert_allclose(np.linalg.norm(directions[:3]), 1.0, rtol=1e-12)
            np.testing.assert_allclose(normal_of(surface, point) @ directions[:3, 0], 0.0, atol=1e-12)


@every_surface
def test_friction_vanishes_without_sliding(kind, orientation_count):
    for surface, _, _, x, rng in surface_cases(kind, orientation_count, 8):
        zero = np.zeros((surface.dimension, 1))
        np.testing.assert_array_equal(surface.friction_directions(x, np.zeros(surface.motion_count)), zero)
        if orientation_count:  # the tool only turns about the contact point
            turning = np.concatenate([np.zeros(2), random_unit(rng)])
            np.testing.assert_array_equal(surface.friction_directions(x, turning), zero)


@every_surface
def test_normal_force_recovers_lambda_from_contact_force(kind, orientation_count):
    for surface, _, _, x, rng in surface_cases(kind, orientation_count, 9):
        mu, normal_force = rng.uniform(0.0, 1.0, 1), rng.uniform(-30.0, 5.0, 1)
        slip = random_slip(surface, rng) if rng.uniform() < 0.8 else np.zeros(surface.motion_count)
        force = (surface.task_jacobian(x)[:1].T + surface.friction_directions(x, slip) * mu) @ normal_force
        np.testing.assert_allclose(surface.normal_force(x, force), normal_force, rtol=1e-12, atol=1e-12)


def test_semicircle_is_planar_position_only():
    semicircle = Semicircle(0.2)
    assert (semicircle.dimension, semicircle.position_dimension) == (2, 2)


# --------------------------------------------------------------------- friction with a robot
class LinearArm(RobotModel):
    """Stand-in robot with x = A q: a point mass m moving in x, M(q) = m A^T A, no gravity."""

    parameter_count = 1
    parameter_names = ("mass",)
    position_dimension = 3

    def __init__(self, coordinates_per_joint: np.ndarray):
        self.matrix = np.asarray(coordinates_per_joint, dtype=float)
        self.dof = self.matrix.shape[0]

    def inertia_basis(self, q):
        return (self.matrix.T @ self.matrix)[None]

    def coriolis_basis(self, q, qd):
        return np.zeros((1, self.dof, self.dof))

    def gravity_basis(self, q):
        return np.zeros((1, self.dof))

    def forward_kinematics(self, q):
        return self.matrix @ q

    def jacobian(self, q):
        return self.matrix.copy()

    def jacobian_dot(self, q, qd):
        return np.zeros((self.dof, self.dof))

    def tool_rotation(self, q):
        return np.eye(self.dof)

    def inverse_kinematics(self, x, branch):
        return np.linalg.solve(self.matrix, x)


def well_conditioned(rng, n):
    """A random n x n matrix with singular values in [0.5, 2]."""
    left, _ = np.linalg.qr(rng.normal(size=(n, n)))
    right, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return left @ np.diag(rng.uniform(0.5, 2.0, n)) @ right


@pytest.mark.parametrize("orientation_count", ORIENTATION_COUNTS)
def test_friction_matrix_and_regressor_on_a_plane(orientation_count):
    """Y_mu mu = B lambda = J_x^-T F_t of (9), (16), F_t = -mu |lambda| along the in-plane velocity."""
    rng = np.random.default_rng(10)
    for _ in range(50):
        plane, _ = random_surface("plane", orientation_count, rng)
        model = LinearArm(well_conditioned(rng, plane.dimension))
        x = near_surface(plane.point(random_motion(plane, 1.0, rng)), 1.0, rng)
        q, qd = model.inverse_kinematics(x, ""), rng.uniform(-1.0, 1.0, plane.dimension)
        kin = task_space.task_kinematics(model, plane, q, qd)
        slip = random_slip(plane, rng)
        mu, normal_force = rng.uniform(0.0, 1.0, 1), rng.uniform(-30.0, 0.0, 1)
        in_plane_velocity = slip[0] * plane.frame[1] + slip[1] * plane.frame[2]
        tangential_force = np.zeros(plane.dimension)
        tangential_force[:3] = mu[0] * normal_force[0] * -in_plane_velocity / np.linalg.norm(in_plane_velocity)
        expected = np.linalg.solve(plane.task_jacobian(x).T, tangential_force)
        regressor = task_space.friction_regressor(plane, kin, slip, normal_force)
        assert regressor.shape == (plane.dimension, 1)
        np.testing.assert_allclose(regressor @ mu, expected, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(
            task_space.friction_matrix(plane, kin, mu, slip) @ normal_force, expected, rtol=0.0, atol=1e-12
        )
        # the same generalised force in joint space: J_q^T B lambda = J^T F_t
        np.testing.assert_allclose(
            kin.joint_task_jacobian.T @ (regressor @ mu), model.jacobian(q).T @ tangential_force, atol=1e-12
        )


def test_plant_slides_a_point_mass_along_a_tilted_plane():
    """Unbounded in-plane limits pass the plant's range check; Newton's law along and across the plane."""
    rng = np.random.default_rng(11)
    plane = Plane(rng.uniform(-1.0, 1.0, 3), random_unit(rng), random_unit(rng), 0)
    model = LinearArm(well_conditioned(rng, 3))
    mass, pressing, pushing, duration = 2.0, 15.0, 3.0, 0.2
    start = plane.point(np.array([0.3, -0.2]))
    applied = -pressing * plane.normal + pushing * plane.frame[1]
    plant = ConstrainedPlant(
        model,
        plane,
        np.array([mass]),
        np.zeros(1),
        sample_time=0.01,
        substeps=2,
        position=model.inverse_kinematics(start, ""),
        velocity=np.zeros(3),
        initial_torque=model.jacobian(np.zeros(3)).T @ applied,
    )
    plant.step(plant.torque, samples=round(duration / plant.sample_time))
    measurement = plant.measure()
    travelled = 0.5 * pushing / mass * duration**2
    np.testing.assert_allclose(
        plane.task_coordinates(model.forward_kinematics(plant.q)), [0.0, 0.3 + travelled, -0.2], atol=1e-12
    )
    np.testing.assert_allclose(measurement.normal_force, [-pressing], rtol=1e-12)


# ------------------------------------------------------------------------- argument checks
@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Plane(np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0], 0), "normal must not be zero"),
        (lambda: Plane(np.zeros(3), [0.0, 0.0, 1.0], np.zeros(3), 0), "first_tangent must not be zero"),
        (lambda: Plane(np.zeros(3), [0.0, 0.0, 1.0], [0.0, 0.0, -2.0], 0), "must not be parallel"),
        (lambda: Plane(np.zeros(3), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 6), "orientation_count"),
        (lambda: Plane(np.zeros(3), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 3.0), "orientation_count"),
        (lambda: Plane(np.zeros(3), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], True), "orientation_count"),
        (lambda: Plane([0.0, np.nan, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0), "point must be finite"),
        (lambda: Plane(np.zeros(3), [0.0, np.inf, 1.0], [1.0, 0.0, 0.0], 0), "normal must be finite"),
        (lambda: Plane(np.zeros(2), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0), "3-vector"),
        (lambda: Sphere([0.0, 0.0, np.nan], 0.1, 0), "center must be finite"),
        (lambda: Sphere(np.zeros(3), 0.0, 0), "radius must be positive"),
        (lambda: Sphere(np.zeros(3), -0.1, 3), "radius must be positive"),
        (lambda: Sphere(np.zeros(3), np.inf, 0), "radius must be positive and finite"),
        (lambda: Sphere(np.zeros(3), 0.1, 0, pole=np.zeros(3)), "pole must not be zero"),
        (lambda: Sphere(np.zeros(3), 0.1, 0, reference_direction=[0.0, 0.0, 3.0]), "must not be parallel"),
        (lambda: Sphere(np.zeros(3), 0.1, 1), "orientation_count"),
        (lambda: Cylinder(np.zeros(3), [0.0, 0.0, 1.0], -1.0, 0, [1.0, 0.0, 0.0]), "radius must be positive"),
        (lambda: Cylinder(np.zeros(3), np.zeros(3), 0.1, 0, [1.0, 0.0, 0.0]), "axis_direction must not be zero"),
        (lambda: Cylinder(np.zeros(3), [0.0, 0.0, 1.0], 0.1, 0, [0.0, 0.0, 1.0]), "must not be parallel"),
        (lambda: Cylinder([np.inf, 0.0, 0.0], [0.0, 0.0, 1.0], 0.1, 0, [1.0, 0.0, 0.0]), "axis_point must be finite"),
        (lambda: Cylinder(np.zeros(3), [0.0, 0.0, 1.0], 0.1, 2, [1.0, 0.0, 0.0]), "orientation_count"),
    ],
)
def test_constructor_rejects_bad_arguments(build, message):
    with pytest.raises(ValueError, match=message):
        build()
