"""Scenario parameters of URDF robots, spatial surfaces and the plant engine: the URDF the ROS way
(a robot_description string) or from a file, and a clear ConfigError naming the key for each mistake."""

import numpy as np
import pytest

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import build_model
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.models.robot_description import read_robot_description
from support import robots
from support.paths import SCENARIOS

UR5_FILE = robots.UR5_DESCRIPTION


@pytest.fixture(scope="module")
def ur5_table():
    return load_scenario(SCENARIOS / "ur5_table.yaml")


def test_robot_description_string_gives_the_model_the_file_gives(ur5_table):
    text = read_robot_description(UR5_FILE)
    given = override_scenario(ur5_table, {"controller": {"robot_description": text, "robot.description_file": ""}})
    from_file, from_text = build_model(ur5_table.controller), build_model(given.controller)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd, a, w = rng.uniform(-1.0, 1.0, (4, 6))
        np.testing.assert_array_equal(from_text.regressor(q, qd, a, w), from_file.regressor(q, qd, a, w))
        np.testing.assert_array_equal(from_text.jacobian(q), from_file.jacobian(q))
    np.testing.assert_array_equal(from_text.nominal_parameters, from_file.nominal_parameters)


def test_the_plant_model_carries_the_payload_and_the_controllers_does_not(ur5_table):
    plant, controller = build_model(ur5_table.plant), build_model(ur5_table.controller)
    assert plant.parameter_names == controller.parameter_names
    difference = plant.nominal_parameters - controller.nominal_parameters
    assert difference[0] == pytest.approx(ur5_table.plant["payload.mass"])
    assert np.all(difference[10:] == 0.0)  # known_rest: the rest of the arm is the URDF's in both


@pytest.mark.parametrize(
    ("section", "changes", "message"),
    [
        ("controller", {"robot.description_file": ""}, "neither robot_description nor robot.description_file"),
        ("controller", {"robot.description_file": "/nowhere/robot.urdf"}, "robot.description_file: .*no such file"),
        ("controller", {"robot.description_file": "package://no_such_package/x.urdf"}, "looked in"),
        ("controller", {"robot.tool_frame": "flange"}, "flange"),
        ("controller", {"robot.coordinates": "planar"}, "6-joint|6 joints|planar"),
        ("controller", {"robot.parameters": ["wrist_9_link"]}, "wrist_9_link"),
        ("controller", {"robot.locked_joints": "elbow_joint"}, "robot.locked_joints: 'elbow_joint' is not name=value"),
        ("controller", {"robot.orientation_reference": [0.0, 1.0]}, "robot.orientation_reference"),
        ("controller", {"surface.type": "semicircle"}, "surface.type"),
        ("controller", {"surface.normal": [0.0, 0.0, 0.0]}, "surface: .*normal"),
        ("controller", {"estimated_parameters": [True] * 3}, "estimated_parameters: expected 11 values"),
        ("plant", {"payload.link": "no_link"}, "no_link"),
        ("plant", {"initial_joint_guess": [0.0]}, "initial_joint_guess: expected 6 values"),
    ],
)
def test_robot_mistakes_are_named(ur5_table, section, changes, message):
    with pytest.raises(ConfigError, match=message):
        override_scenario(ur5_table, {section: changes})


def test_a_seven_joint_arm_is_refused_with_a_hint_to_lock_one(ur5_table):
    panda = {
        "robot.description_file": "package://example-robot-data/robots/panda_description/urdf/panda.urdf",
        "robot.tool_frame": "panda_hand_tcp",
        "robot.locked_joints": "panda_finger_joint1=0, panda_finger_joint2=0",
    }
    with pytest.raises(ConfigError, match=r"7-joint arm.*locked_joints"):
        override_scenario(ur5_table, {"controller": panda})


def test_engine_and_parameter_sources_are_checked():
    baseline = load_scenario(SCENARIOS / "baseline.yaml")
    with pytest.raises(ConfigError, match=r"plant_sim.engine: mujoco simulates a URDF robot on a plane"):
        override_scenario(baseline, {"plant": {"engine": "mujoco"}})
    with pytest.raises(ConfigError, match=r"parameters_source: 'description' needs robot.model urdf"):
        override_scenario(baseline, {"plant": {"parameters_source": "description"}})
    with pytest.raises(ConfigError, match=r"plant_sim.engine: must be one of"):
        override_scenario(baseline, {"plant": {"engine": "bullet"}})
