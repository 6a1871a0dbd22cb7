"""The compiled core against the general path and against the numbers it had before it was made fast.

The SCARA's compiled kernels (models.model_kernels) write M, C qd, Y and x, J, dJ/dt in closed
form, and the controller runs its whole step in one compiled call for it; the general path is
the one every model without a kernel kind takes (a URDF arm): M, C, g as beta-weighted sums of
the per-parameter bases of (40), and the controller's step split around the model's Python
terms. Both must agree to 1e-12 on random states and, through a whole closed loop, to 1e-10;
every shipped scenario must reproduce the numbers recorded before the speed work
(tests/data/reference_runs.json).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from adaptive_force_control import small_linalg
from adaptive_force_control.analysis.metrics import compute_metrics
from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.surfaces.surface import ConstraintSurface, Semicircle
from support.reference_runs import (
    REFERENCE_DURATION,
    REFERENCE_FILE,
    REFERENCE_STRIDE,
    SCENARIO_DIRECTORY,
    fingerprint,
    reference_run,
    shipped_scenarios,
)

#: gf_1 is the paper's unstable example: its force oscillation grows about 20-fold every 50 ms
#: before contact is lost at 1.385 s, and so does any rounding difference, from 1e-16 at the
#: start to ~1e-8 by t = 1 s. Its numbers are compared where the growth has not yet reached 1e-10.
UNSTABLE_COMPARISON_END = {"gf_1": 0.8}


class GeneralScara(ScaraRobot):
    """The SCARA through the general path: the bases of (40), no kernel kind (the controller's split step)."""

    kernel_kind = None
    inertia = RobotModel.inertia
    coriolis = RobotModel.coriolis
    bias_forces = RobotModel.bias_forces
    regressor = RobotModel.regressor


def random_states(count: int, seed: int = 3) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(-np.pi, np.pi, 2), rng.normal(0.0, 2.0, 2), rng.normal(0.0, 5.0, 2), rng.uniform(0.05, 2.0, 3))
        for _ in range(count)
    ]


def test_scara_closed_forms_equal_the_weighted_bases():
    fast, general = ScaraRobot((1.0, 0.8), (-0.5, 0.1)), GeneralScara((1.0, 0.8), (-0.5, 0.1))
    for q, qd, a, beta in random_states(200):
        np.testing.assert_allclose(fast.inertia(q, beta), general.inertia(q, beta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.coriolis(q, qd, beta), general.coriolis(q, qd, beta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.bias_forces(q, qd, beta), general.bias_forces(q, qd, beta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.regressor(q, qd, a, qd), general.regressor(q, qd, a, qd), rtol=0, atol=1e-12)


def test_scara_shared_kinematics_match_finite_differences():
    """J is d x / d q and dJ/dt is d/dt J(q + t qd) at t = 0, both by central differences."""
    robot, h = ScaraRobot((1.0, 0.8), (-0.5, 0.1)), 1e-6
    for q, qd, _, _ in random_states(50):
        x, jacobian, jacobian_dot = robot.kinematics(q, qd)
        np.testing.assert_allclose(x, robot.forward_kinematics(q), rtol=0, atol=0)
        columns = [
            (robot.forward_kinematics(q + h * e) - robot.forward_kinematics(q - h * e)) / (2 * h) for e in np.eye(2)
        ]
        np.testing.assert_allclose(jacobian, np.column_stack(columns), atol=1e-8)
        rate = (robot.jacobian(q + h * qd) - robot.jacobian(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(jacobian_dot, rate, atol=1e-7 * (1.0 + np.abs(qd).max()))


def test_semicircle_task_frame_matches_finite_differences():
    fast, h = Semicircle(0.5), 1e-6
    rng = np.random.default_rng(5)
    for _ in range(100):
        x, xd = rng.uniform(-1.0, 1.0, 2), rng.normal(0.0, 1.0, 2)
        _, task_jacobian, task_jacobian_dot = fast.task_frame(x, xd)
        columns = [(fast.task_coordinates(x + h * e) - fast.task_coordinates(x - h * e)) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(task_jacobian, np.column_stack(columns), rtol=1e-6, atol=1e-7)
        rate = (fast.task_jacobian(x + h * xd) - fast.task_jacobian(x - h * xd)) / (2 * h)
        np.testing.assert_allclose(task_jacobian_dot, rate, rtol=1e-5, atol=1e-6)


def closed_loop_torques(scenario, model: RobotModel, surface: ConstraintSurface, samples: int) -> np.ndarray:
    """Torques of ``samples`` controller steps closing the loop on the rigid plant, both on ``model``."""
    plant = build_plant(scenario.plant, model, surface)
    controller = build_controller(scenario.controller, model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    torques = []
    for _ in range(samples):
        measured = plant.measure()
        output = controller.step(
            Measurement(measured.position, measured.velocity, measured.contact_force), trajectory.at(measured.time)
        )
        torques.append(np.concatenate([output.torque, [output.signals.q_sigma_min]]))
        plant.step(output.torque)
    return np.array(torques)


@pytest.mark.parametrize("name", ["baseline", "kf_0", "no_adaptation"])
def test_closed_loop_on_the_fast_path_equals_the_general_path(name):
    scenario = load_scenario(SCENARIO_DIRECTORY / f"{name}.yaml")
    fast = build_model(scenario.plant)
    assert type(fast) is ScaraRobot and type(build_surface(scenario.plant)) is Semicircle
    general = GeneralScara((fast.l1, fast.l2), tuple(fast.base))
    radius = build_surface(scenario.plant).radius
    samples = 400  # 2 s: the motion starts, friction reverses, the estimates move
    torques_fast = closed_loop_torques(scenario, fast, Semicircle(radius), samples)
    torques_general = closed_loop_torques(scenario, general, Semicircle(radius), samples)
    np.testing.assert_allclose(torques_fast, torques_general, rtol=0, atol=1e-10)


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda path: path.stem)
def test_shipped_scenarios_reproduce_the_numbers_recorded_before_the_speed_work(path):
    recorded = json.loads(REFERENCE_FILE.read_text())[path.stem]
    now = fingerprint(reference_run(path))
    assert now["termination"] == recorded["termination"]
    assert now["samples"] == recorded["samples"]
    end = UNSTABLE_COMPARISON_END.get(path.stem, REFERENCE_DURATION)
    stored = round(end / load_scenario(path).sample_time / REFERENCE_STRIDE) + 1
    for name, values in recorded["series"].items():
        np.testing.assert_allclose(
            np.asarray(now["series"][name])[:stored], np.asarray(values)[:stored], rtol=0, atol=1e-10, err_msg=name
        )


@pytest.mark.parametrize("size", [1, 2, 3, 6])
def test_conditioned_inverse_refuses_exactly_below_the_threshold(size):
    """Accepted iff sigma_min >= threshold (the SVD decides near it); the inverse is the inverse."""
    rng = np.random.default_rng(size)
    for _ in range(200):
        u, _, vt = np.linalg.svd(rng.normal(size=(size, size)))
        singular_values = rng.uniform(0.5, 3.0, size)
        singular_values[-1] = 10.0 ** rng.uniform(-4, 0)
        a = u @ np.diag(singular_values) @ vt
        smallest = np.linalg.svd(a, compute_uv=False)[-1]
        threshold = smallest * rng.choice([0.5, 0.999, 1.001, 2.0, 1e-3])
        inverse, reported, regular = small_linalg.conditioned_inverse(a, threshold)
        if smallest >= threshold:
            assert regular and threshold <= reported <= smallest * (1 + 1e-6)
            np.testing.assert_allclose(inverse @ a, np.eye(size), atol=1e-6 / smallest)
        else:
            assert not regular and reported == pytest.approx(smallest, rel=1e-6)
    assert not small_linalg.conditioned_inverse(np.zeros((size, size)), 1e-6)[2]


def test_a_run_without_diagnostics_has_every_other_series_unchanged():
    scenario = override_scenario(load_scenario(SCENARIO_DIRECTORY / "baseline.yaml"), {"experiment": {"duration": 1.0}})
    full, lean = run(scenario), run(scenario, diagnostics=False)
    assert set(full.series) - set(lean.series) == {"q_sigma_min"}
    for name, values in lean.series.items():
        np.testing.assert_array_equal(values, full.series[name], err_msg=name)
    assert compute_metrics(lean.series) == compute_metrics(full.series)
