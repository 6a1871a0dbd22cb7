"""A running controller's run-time changes load nothing: after its loop is built (what the node does
before its first state), a parameter change, ~/reset_estimates and ~/freeze_adaptation run on the
kernels' library, without importing numba.

The first run-time change once imported numba and loaded the projection's kernel in the loop's
thread (0.6-0.9 s): the simulator's command timeout stopped applying the controller's torque and
the robot lost its contact. Each case runs in a fresh interpreter: numba is not imported there
unless a kernel the library lacks is called.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from support.paths import BASELINE, SCENARIOS

CODE = """
import json, sys
from adaptive_force_control import compiled
at_import = compiled.AHEAD_OF_TIME
from adaptive_force_control.configuration.controller_builders import build_control_loop
from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA
from adaptive_force_control.configuration.controller_updates import apply_parameter_changes
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, validate_node
from adaptive_force_control.configuration.scenario import load_scenario
params = validate_node(CONTROLLER_NODE, load_scenario(sys.argv[1]).controller, CONTROLLER_NODE_SCHEMA)
loop = build_control_loop(params)
loop.controller.warm_up()
before = {"library": compiled.AHEAD_OF_TIME, "numba": "numba" in sys.modules}
changes = {"adaptation": False, "parameter_upper_bound": [1e6] * len(params["parameter_upper_bound"])}
params, refusal = apply_parameter_changes(loop, params, changes)
loop.controller.reset_estimates()
loop.controller.freeze_adaptation(True)
after = {"library": compiled.AHEAD_OF_TIME, "numba": "numba" in sys.modules}
print(json.dumps({"at_import": at_import, "before": before, "refusal": refusal, **after}))
"""


@pytest.mark.parametrize("scenario", [BASELINE, SCENARIOS / "ur5_table.yaml"])
def test_run_time_changes_load_no_kernel(scenario):
    result = subprocess.run([sys.executable, "-c", CODE, str(scenario)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    outcome = json.loads(result.stdout.strip().splitlines()[-1])
    if not outcome.pop("at_import"):
        pytest.skip("no kernels' library here (AFC_KERNELS=jit, NUMBA_DISABLE_JIT=1 or none built): nothing to load")
    assert outcome == {
        "before": {"library": True, "numba": False},
        "refusal": None,
        "library": True,
        "numba": False,
    }
