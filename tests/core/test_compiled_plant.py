"""The compiled rigid plant: the KKT solve against its defining equations, the compiled run against
the same code interpreted (NUMBA_DISABLE_JIT=1, a subprocess), and its bookkeeping.
"""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.control import task_space
from adaptive_force_control.plants import stage_terms
from adaptive_force_control.plants.constrained_system import constrained_solve
from adaptive_force_control.plants.plant_interface import state_on_surface
from adaptive_force_control.plants.rigid_plant import ConstrainedPlant
from adaptive_force_control.runners.experiment import run
from support.reference_runs import shipped_scenarios

#: long enough for the plant's events to matter on the SCARA (a friction reversal at ~0.05 s), short
#: enough that the interpreted run (every kernel as plain Python) stays a few seconds
SHORT_RUN = 0.15
COMPARED = ("q", "qd", "torque", "normal_force", "motion_error")
INTERPRETED_RUN = """
import json, sys
import numpy as np
from adaptive_force_control.compiled import INTERPRETED
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.runners.experiment import run
assert INTERPRETED, "NUMBA_DISABLE_JIT=1 must run the kernels interpreted"
out = {}
duration, names, paths = float(sys.argv[1]), sys.argv[2].split(","), sys.argv[3:]
for path in paths:
    result = run(override_scenario(load_scenario(path), {"experiment": {"duration": duration}}))
    out[path] = {"termination": result.termination, "reversals": list(result.reversals),
                 "series": {name: np.asarray(result.series[name]).tolist() for name in names}}
print(json.dumps(out))
"""


def rigid(path) -> bool:
    return load_scenario(path).plant["engine"] == "rigid"


def test_the_kkt_solve_satisfies_both_rows_of_the_constrained_dynamics():
    """M qdd + A lambda = f and G qdd = c, for random SPD M, full-rank A and G (n = 2 and 6, m = 1-3)."""
    rng = np.random.default_rng(11)
    for n, m in [(2, 1), (6, 1), (6, 3)]:
        for _ in range(50):
            root = rng.normal(size=(n, n))
            inertia = root @ root.T + n * np.eye(n)
            columns, rows = rng.normal(size=(n, m)), rng.normal(size=(m, n))
            row_acceleration, force = rng.normal(size=m), rng.normal(size=n)
            qdd, multipliers = constrained_solve(np.linalg.inv(inertia), columns, rows, row_acceleration, force)
            np.testing.assert_allclose(inertia @ qdd + columns @ multipliers, force, rtol=0, atol=1e-11)
            np.testing.assert_allclose(rows @ qdd, row_acceleration, rtol=0, atol=1e-11)


def test_every_shipped_rigid_scenario_runs_the_same_compiled_and_interpreted():
    paths = [str(path) for path in shipped_scenarios() if rigid(path)]
    assert len(paths) >= 3, "the shipped scenarios use the rigid plant"
    environment = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    finished = subprocess.run(
        [sys.executable, "-c", INTERPRETED_RUN, str(SHORT_RUN), ",".join(COMPARED), *paths],
        env=environment,
        capture_output=True,
        text=True,
        check=False,
        timeout=1200,
    )
    assert finished.returncode == 0, finished.stderr[-3000:]
    interpreted = json.loads(finished.stdout.strip().splitlines()[-1])
    for path in paths:
        compiled = run(override_scenario(load_scenario(path), {"experiment": {"duration": SHORT_RUN}}))
        other = interpreted[path]
        assert compiled.termination == other["termination"], path
        np.testing.assert_allclose(compiled.reversals, other["reversals"], rtol=0, atol=1e-10, err_msg=path)
        for name in COMPARED:
            np.testing.assert_allclose(
                np.asarray(compiled.series[name]), np.asarray(other["series"][name]), rtol=0, atol=1e-10,
                err_msg=f"{path}: {name}",
            )  # fmt: skip


def test_a_robot_without_kernels_is_reached_through_the_registry_and_let_go_with_its_plant(
    scara, semicircle, true_beta
):
    class PythonScara(type(scara)):
        kernel_kind = None

    robot = PythonScara((scara.l1, scara.l2), tuple(scara.base))
    q, qd = state_on_surface(robot, semicircle, [-0.1], [0.05], "up")
    preload = task_space.task_kinematics(robot, semicircle, q, qd).joint_task_jacobian.T @ np.array([-10.0, 0.0])
    plant = ConstrainedPlant(robot, semicircle, true_beta, [0.2], 0.005, 2, q, qd, initial_torque=preload)
    handle = plant._constants.handle
    assert stage_terms._REGISTRY[handle][0] is robot
    plant.step(preload)
    assert plant.samples == 1 and np.all(np.isfinite(plant.q))
    del plant
    gc.collect()
    assert handle not in stage_terms._REGISTRY


@pytest.mark.parametrize("substeps", [1, 3])
def test_a_step_reports_every_reversal_of_its_substeps_once(scara, semicircle, true_beta, substeps):
    """Pushed back and forth across zero velocity, each reversal is recorded once, in time order,
    inside the sample it happened in."""
    q, qd = state_on_surface(scara, semicircle, [-0.1], [0.02], "up")
    plant = ConstrainedPlant(scara, semicircle, true_beta, [0.2], 0.005, substeps, q, qd)
    for k in range(400):
        jq = task_space.task_kinematics(scara, semicircle, plant.q, plant.qd).joint_task_jacobian
        before = len(plant.reversals)
        plant.step(jq.T @ np.array([-10.0, 8.0 * np.sin(2.0 * np.pi * 4.0 * k * 0.005)]))
        for time in plant.reversals[before:]:
            assert (plant.samples - 1) * 0.005 <= time <= plant.samples * 0.005
    assert len(plant.reversals) > 4
    assert np.all(np.diff(plant.reversals) > 0.0)
