"""Markers by kind, and the shared fixtures: the SCARA robot and semicircle surface of Section 4.

The kinds (``./test.sh -m KIND``):
  core      ROS-free (tests/core): the core, the configuration, the runners, the ROS-free parts of
            the ROS package; no rclpy and no processes of the graph
  ros       through rclpy or the ROS graph (tests/ros): nodes, bags, replay, the run scripts
  realtime  on the wall clock, with bounds a loaded machine can miss (a subset of ros): left out
            of a run that selects no marker (./test.sh, CI), run with -m realtime
  soak      long runs: a bounded version by default, the full one with AFC_SOAK=1
"""

import numpy as np
import pytest

from adaptive_force_control.control.control_loop import ControlLoop
from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.surfaces.surface import Semicircle

#: the folder a test lives in gives its kind
FOLDER_MARKERS = {"core": "core", "ros": "ros"}
#: how many real-time tests a run that chose no kind left out
REALTIME_LEFT_OUT = pytest.StashKey[int]()


def pytest_ignore_collect(collection_path, config: pytest.Config) -> bool | None:
    """With -m core, tests/ros is not even imported: the core suite runs where no ROS is installed."""
    if config.option.markexpr == "core" and collection_path.name == "ros" and collection_path.parent.name == "tests":
        return True
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        folder = item.path.parent.name
        if folder not in FOLDER_MARKERS:
            raise pytest.UsageError(f"{item.nodeid}: a test lives in tests/core or tests/ros")
        item.add_marker(FOLDER_MARKERS[folder])
    if not config.option.markexpr:  # no kind chosen: everything but the real-time tests
        realtime = [item for item in items if item.get_closest_marker("realtime")]
        if realtime:
            config.hook.pytest_deselected(items=realtime)
            items[:] = [item for item in items if not item.get_closest_marker("realtime")]
            config.stash[REALTIME_LEFT_OUT] = len(realtime)


def pytest_terminal_summary(terminalreporter, config: pytest.Config) -> None:
    left_out = config.stash.get(REALTIME_LEFT_OUT, 0)
    if left_out:
        terminalreporter.write_line(
            f"{left_out} real-time tests left out (they need a machine with real-time margin): ./test.sh -m realtime"
        )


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


@pytest.fixture
def control_loop_answers(monkeypatch):
    """The torque of every sample ControlLoop.compute answers with a computed step, in call order, in
    this process (ControlLoop.compute wrapped): what tells that a runner computes through the loop."""
    torques: list[np.ndarray] = []
    original = ControlLoop.compute

    def counted(self, clock):
        answer = original(self, clock)
        if answer is not None and answer.step is not None:
            torques.append(np.array(answer.torque))
        return answer

    monkeypatch.setattr(ControlLoop, "compute", counted)
    return torques
