"""The compiled core: compiled and interpreted (NUMBA_DISABLE_JIT=1) runs agree, the kernels' Jacobians are
derivatives, and warm_up() compiles without touching the controller's state."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import build_controller
from adaptive_force_control.configuration.plant_builders import build_plant
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.controller import Measurement
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.surfaces.cylinder import Cylinder
from adaptive_force_control.surfaces.plane import Plane
from adaptive_force_control.surfaces.sphere import Sphere
from adaptive_force_control.surfaces.surface import Semicircle
from support.reference_runs import SCENARIO_DIRECTORY, shipped_scenarios

#: computed samples of each compiled / interpreted comparison run
COMPARED_SAMPLES = 12
#: runs in a fresh interpreter (NUMBA_DISABLE_JIT=1 is read when numba is imported): the run's series
INTERPRETED_RUN = """
import json, sys
import numpy as np
from adaptive_force_control.compiled import INTERPRETED
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
assert INTERPRETED
scenario = load_scenario(sys.argv[1])
short = override_scenario(scenario, {"experiment": {"duration": int(sys.argv[2]) * scenario.sample_time}})
result = run(short)
series = {name: np.asarray(values, dtype=float).tolist() for name, values in result.series.items()}
print(json.dumps({"termination": result.termination, "series": series}))
"""


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda path: path.stem)
def test_compiled_and_interpreted_runs_agree(path):
    scenario = load_scenario(path)
    short = override_scenario(scenario, {"experiment": {"duration": COMPARED_SAMPLES * scenario.sample_time}})
    compiled = run(short)
    process = subprocess.run(
        [sys.executable, "-c", INTERPRETED_RUN, str(path), str(COMPARED_SAMPLES)],
        env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
        capture_output=True,
        text=True,
        check=False,
    )
    assert process.returncode == 0, process.stderr
    interpreted = json.loads(process.stdout.strip().splitlines()[-1])
    assert interpreted["termination"] == compiled.termination
    assert set(interpreted["series"]) == set(compiled.series)
    for name, values in interpreted["series"].items():
        np.testing.assert_allclose(
            np.asarray(compiled.series[name], dtype=float), np.asarray(values), rtol=0, atol=1e-10, err_msg=name
        )


SURFACES = {
    "semicircle": (Semicircle(0.5), np.array([0.3, 0.45])),
    "plane": (Plane((0.1, 0.2, 0.3), (0.2, 0.1, 1.0), (1.0, 0.0, 0.0), 3), np.array([0.2, -0.1, 0.5, 0.1, 0.2, -0.3])),
    "sphere": (Sphere((0.0, 0.1, 0.0), 0.4, 0), np.array([0.1, 0.2, 0.5])),
    "cylinder": (
        Cylinder((0.0, 0.0, 0.2), (0.0, 0.3, 1.0), 0.3, 3, (1.0, 0.0, 0.0)),
        np.array([0.35, 0.1, 0.4, 0.3, -0.2, 0.1]),
    ),
}


@pytest.mark.parametrize("name", SURFACES)
def test_surface_kernels_jacobians_are_derivatives(name):
    """J_x = dr/dx and dJ_x/dt = d/dt J_x(x + t xd) at t = 0, by central differences, near several points."""
    surface, x0 = SURFACES[name]
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(20):
        x = x0 + rng.normal(0.0, 0.02, x0.shape)
        xd = rng.normal(0.0, 1.0, x0.shape)
        _, task_jacobian, task_jacobian_dot = surface.task_frame(x, xd)
        r = surface.task_coordinates
        columns = [(r(x + h * e) - r(x - h * e)) / (2 * h) for e in np.eye(len(x))]
        np.testing.assert_allclose(task_jacobian, np.column_stack(columns), rtol=0, atol=1e-7)
        rate = (surface.task_jacobian(x + h * xd) - surface.task_jacobian(x - h * xd)) / (2 * h)
        np.testing.assert_allclose(task_jacobian_dot, rate, rtol=0, atol=1e-6)
        # the surface point round trip: r_f = 0 and r_p back at the point of the surface
        motion = surface.task_coordinates(x)[1:]
        on_surface = surface.task_coordinates(surface.point(motion))
        np.testing.assert_allclose(on_surface, np.concatenate([[0.0], motion]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["baseline.yaml", "ur5_table.yaml"])
def test_warm_up_leaves_the_controller_as_it_was(name):
    """Samples of a controller warmed up mid-run (pending rates, a force integral, moved estimates) are
    bit for bit those of one never warmed up."""
    scenario = load_scenario(SCENARIO_DIRECTORY / name)
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    plant = build_plant(scenario.plant, model, surface)
    trajectory = build_trajectory(scenario.trajectory)
    controllers = [build_controller(scenario.controller, build_model(scenario.controller), surface) for _ in range(2)]
    for sample in range(30):
        measured = plant.measure()
        measurement = Measurement(measured.position, measured.velocity, measured.contact_force)
        if sample in (0, 10):
            controllers[1].warm_up()
        outputs = [controller.step(measurement, trajectory.at(measured.time)) for controller in controllers]
        np.testing.assert_array_equal(outputs[0].torque, outputs[1].torque)
        np.testing.assert_array_equal(outputs[0].signals.parameter_estimate, outputs[1].signals.parameter_estimate)
        assert outputs[0].signals.q_sigma_min == outputs[1].signals.q_sigma_min
        plant.step(outputs[0].torque)
    states = [controller.estimator_state() for controller in controllers]
    np.testing.assert_array_equal(states[0].parameter_clip_count, states[1].parameter_clip_count)
    assert not np.array_equal(states[0].parameter_estimate, scenario.controller["initial_parameters"])
