"""Scenario files: the parameter schema of every node and the objects built from it.

A scenario is one ROS 2 parameter file with sections for the nodes ``plant_sim``,
``trajectory`` and ``adaptive_controller``, shared parameters under ``/**`` and run
settings under ``experiment`` (a section no node reads). Every parameter has a default,
and the defaults are the paper's baseline of Section 4.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from adaptive_force_control.configuration.parameters import (
    SHARED_SECTION,
    ConfigError,
    Spec,
    read_parameter_file,
    validate_section,
)
from adaptive_force_control.configuration.robot_builders import (
    PARAMETER_SOURCES,
    PLANT_ENGINES,
    ROBOT_MODELS,
    SURFACE_TYPES,
    build_model,
    build_surface,
    initial_estimates,
    locked_joints,
    payload,
    robot_description,
    true_parameters,
)
from adaptive_force_control.control.controller import (
    AdaptiveForceMotionController,
    ControllerGains,
    EstimateBounds,
    FrictionCompensation,
    SignAtRest,
    project_onto_bounds,
)
from adaptive_force_control.control.force_filter import FirstOrderLowPass
from adaptive_force_control.control.input_validation import InputLimits
from adaptive_force_control.control.safety import SafeTorque, SafetyLimits, SafetySupervisor, TorqueLimitAction
from adaptive_force_control.control.supervised_control import SupervisedController
from adaptive_force_control.control.task_space import task_inertia, task_kinematics
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.models.scara import ELBOW_BRANCHES
from adaptive_force_control.plants.mujoco_settings import (
    DEFAULT_MAX_LOST_CONTACT_STEPS,
    DEFAULT_PROBE_RADIUS,
    DEFAULT_SOLIMP,
    DEFAULT_SOLREF,
    DEFAULT_SOLREFFRICTION,
    DEFAULT_TIMESTEP,
)
from adaptive_force_control.plants.rigid_plant import ConstrainedPlant, state_on_surface
from adaptive_force_control.sensing.sensor_chain import SensorChain, settings_from_parameters
from adaptive_force_control.sensing.sensor_schedule import COMMAND_LOSS_ACTIONS
from adaptive_force_control.surfaces.surface import ConstraintSurface
from adaptive_force_control.trajectories.trajectory import Harmonics, TaskTrajectory

if TYPE_CHECKING:
    from adaptive_force_control.plants.mujoco_plant import MujocoPlant

PLANT_NODE = "plant_sim"
TRAJECTORY_NODE = "trajectory"
CONTROLLER_NODE = "adaptive_controller"
EXPERIMENT_SECTION = "experiment"

_R = 0.2
_PAPER_MOTION = -_R * math.pi / 6.0  # r_pd = -(R pi/6)(1 + cos(0.5 pi t))

SHARED_SCHEMA: dict[str, Spec] = {
    "use_sim_time": Spec("bool", False, doc="ROS 2: follow /clock (set by the run script for simulated runs)"),
    "sample_time": Spec("float", 0.005, minimum=1e-9, doc="controller and sensor sample time T (s)"),
    "joints": Spec("str[]", ["joint1", "joint2"], doc="joint names, in the order of the command array"),
    "robot.model": Spec(
        "str", "scara", choices=ROBOT_MODELS, doc="scara: the analytic SCARA of (40); urdf: a URDF through pinocchio"
    ),
    "robot.link_lengths": Spec("float[]", [0.36, 0.24], minimum=1e-6, doc="scara: l1, l2 (m)"),
    "robot.base_position": Spec("float[]", [-0.5, 0.0], doc="scara: base in the task frame (m); (-d, 0) in (40)"),
    "robot_description": Spec(
        "str", "", doc="urdf: the URDF text (as ros2_control's robot_description); empty: robot.description_file"
    ),
    "robot.description_file": Spec(
        "str", "", doc="urdf: URDF file path or package://<package>/<path>, read when robot_description is empty"
    ),
    "robot.tool_frame": Spec("str", "tool0", doc="urdf: the frame whose origin is the tool (contact) point"),
    "robot.coordinates": Spec(
        "str",
        "pose",
        choices=("pose", "planar"),
        doc="urdf: x = [tool position; roll-pitch-yaw from robot.orientation_reference] (6 joints), or the "
        "tool's (x, y) (2 joints); other joint counts are refused (lock joints to get there)",
    ),
    "robot.parameters": Spec(
        "str[]",
        ["*"],
        doc="urdf: beta: link names (their 10 inertial parameters), '*' (all) or combinations such as "
        "'0.36*link2.mx'; whatever they leave out is one known parameter, known_rest = 1 (docs/robots.md)",
    ),
    "robot.locked_joints": Spec("str", "", doc="urdf: joints held fixed, 'name=value, name=value' (rad or m)"),
    "robot.orientation_reference": Spec(
        "float[]", [0.0, 0.0, 0.0], doc="urdf pose: roll, pitch, yaw (rad) of the tool orientation where theta = 0"
    ),
    "robot.gravity": Spec("float[]", [0.0, 0.0, -9.81], doc="urdf: gravity in the URDF's world frame (m/s^2)"),
    "surface.type": Spec("str", "semicircle", choices=SURFACE_TYPES),
    "surface.radius": Spec("float", _R, minimum=1e-6, doc="R of (41), or of the sphere or cylinder (m)"),
    "surface.point": Spec("float[]", [0.0, 0.0, 0.0], doc="plane: a point o on it (m)"),
    "surface.normal": Spec("float[]", [0.0, 0.0, 1.0], doc="plane: normal n, towards the free side"),
    "surface.tangent": Spec(
        "float[]", [1.0, 0.0, 0.0], doc="plane: first tangent t1; sphere, cylinder: the reference direction"
    ),
    "surface.center": Spec("float[]", [0.0, 0.0, 0.0], doc="sphere: centre; cylinder: a point on the axis (m)"),
    "surface.axis": Spec("float[]", [0.0, 0.0, 1.0], doc="sphere: pole; cylinder: axis direction"),
    "task.constraint_coordinates": Spec("str[]", ["r_f"], doc="names of r_f entries"),
    "task.motion_coordinates": Spec("str[]", ["r_p"], doc="names of r_p entries"),
    "task.frame_id": Spec("str", "task", doc="name of the task frame (a wrench in it is F on the surface)"),
    "sensor.frame_id": Spec("str", "tool0", doc="wrist force sensor frame; turns with the tool"),
    "sensor.mounting_angle": Spec("float", 0.0, doc="sensor frame's rotation about z from the tool frame (rad)"),
}

PLANT_SCHEMA: dict[str, Spec] = {
    "parameters": Spec("float[]", [0.363, 0.353, 3.694], doc="true beta (parameters_source = list)"),
    "parameters_source": Spec(
        "str", "list", choices=PARAMETER_SOURCES, doc="true beta from parameters, or (urdf) the URDF's with the payload"
    ),
    "engine": Spec(
        "str", "rigid", choices=PLANT_ENGINES, doc="rigid: the rigid sampled-data plant; mujoco: MuJoCo (urdf, plane)"
    ),
    "payload.link": Spec("str", "", doc="urdf: link carrying a payload the controller does not know; empty: none"),
    "payload.mass": Spec("float", 0.0, minimum=0.0, doc="payload mass (kg)"),
    "payload.center_of_mass": Spec("float[]", [0.0, 0.0, 0.0], doc="payload centre of mass in the link frame (m)"),
    "payload.inertia": Spec(
        "float[]", [0.0] * 6, doc="payload ixx, ixy, ixz, iyy, iyz, izz about its centre of mass (kg m^2)"
    ),
    "initial_joint_guess": Spec(
        "float[]", [0.0], doc="urdf pose (elbow = seed): joint angles the inverse kinematics starts from"
    ),
    "mujoco.timestep": Spec("float", DEFAULT_TIMESTEP, minimum=1e-9, doc="mujoco: physics step (s), divides T"),
    "mujoco.probe_radius": Spec("float", DEFAULT_PROBE_RADIUS, minimum=1e-9, doc="mujoco: probe sphere radius (m)"),
    "mujoco.solref": Spec(
        "float[]", list(DEFAULT_SOLREF), doc="mujoco: normal contact solref (time constant, damping)"
    ),
    "mujoco.solreffriction": Spec("float[]", list(DEFAULT_SOLREFFRICTION), doc="mujoco: friction rows' solref"),
    "mujoco.solimp": Spec("float[]", list(DEFAULT_SOLIMP), doc="mujoco: contact solimp"),
    "mujoco.max_lost_contact_steps": Spec(
        "int", DEFAULT_MAX_LOST_CONTACT_STEPS, minimum=0, doc="mujoco: physics steps without contact before a fault"
    ),
    "friction": Spec("float[]", [0.2], minimum=0.0, doc="true Coulomb friction coefficient mu"),
    "substeps": Spec("int", 1, minimum=1, doc="RK4 substeps per sample (1 is converged at T = 5 ms; see benchmark)"),
    "initial_motion": Spec("float[]", [2.0 * _PAPER_MOTION], doc="r_p(0) (m)"),
    "initial_motion_velocity": Spec("float[]", [0.0], doc="dr_p/dt(0) (m/s)"),
    "elbow": Spec(
        "str",
        "up",
        choices=(*ELBOW_BRANCHES, "seed"),
        doc="inverse-kinematics branch: up = elbow above the base-to-tool line (q2 < 0); seed: from "
        "initial_joint_guess (urdf pose)",
    ),
    "initial_normal_force": Spec("float[]", [0.0], doc="preload lambda held by the torque before t = 0 (N)"),
    "unilateral_contact": Spec("bool", True, doc="stop the run if the surface would have to pull"),
    "min_jacobian_singular_value": Spec("float", 1e-3, minimum=0.0),
    "effort_limits": Spec(
        "float[]", [100.0, 100.0], minimum=0.0, doc="ROS: per-joint torque a command may ask for (N m); beyond: refused"
    ),
    # the sensor chain (sensing.py; all off by default): read by the in-process runner and every mode
    "sensing.seed": Spec("int", 0, minimum=0, doc="seed of the sensing noise and drops"),
    "sensing.position_noise": Spec("float", 0.0, minimum=0.0, doc="std of the Gaussian noise on each q (rad)"),
    "sensing.velocity_noise": Spec("float", 0.0, minimum=0.0, doc="std of the Gaussian noise on each dq/dt (rad/s)"),
    "sensing.force_noise": Spec(
        "float", 0.0, minimum=0.0, doc="std of the Gaussian noise on each force component, sensor frame (N)"
    ),
    "sensing.position_bias": Spec("float[]", [0.0, 0.0], doc="constant bias on q, one per joint (rad)"),
    "sensing.force_bias": Spec("float[]", [0.0, 0.0], doc="constant force bias (x, y) in the sensor frame (N)"),
    "sensing.delay": Spec(
        "int", 0, minimum=0, doc="each reading arrives this many samples of its stream late, stamped when sampled"
    ),
    "sensing.joint_state_drop": Spec("float", 0.0, minimum=0.0, doc="probability in [0, 1) that a joint state is lost"),
    "sensing.wrench_drop": Spec("float", 0.0, minimum=0.0, doc="probability in [0, 1) that a wrench is lost"),
    "sensing.tare_at_start": Spec(
        "bool", False, doc="tare the force sensor before t = 0 (clean when initial_normal_force is 0)"
    ),
    # ROS node only (the in-process runner ignores these):
    "mode": Spec(
        "str",
        "lockstep",
        choices=("lockstep", "realtime", "free_running"),
        doc="ROS: sample on command, on the wall clock, or as a free-running robot driver (driver.*)",
    ),
    "stop_time": Spec("float", 0.0, minimum=0.0, doc="ROS: stop after this simulated time (s); 0 runs until stopped"),
    "required_state_subscribers": Spec("int", 1, minimum=0, doc="ROS: /joint_states subscribers needed before t = 0"),
    "required_wrench_subscribers": Spec("int", 1, minimum=0, doc="ROS: wrench subscribers needed before t = 0"),
    "required_clock_subscribers": Spec(
        "int", 0, minimum=0, doc="ROS lockstep, realtime: reliable /clock subscribers (a recorder) needed before t = 0"
    ),
    "startup_timeout": Spec("float", 60.0, minimum=0.0, doc="ROS: wall seconds to wait for the graph"),
    "command_timeout": Spec("float", 10.0, minimum=0.0, doc="ROS lockstep: wall seconds to wait for a command"),
    "progress_period": Spec("float", 1.0, minimum=0.0, doc="ROS: simulated seconds between progress lines"),
    "stats_output": Spec("str", "", doc="ROS real-time mode: write latency and jitter figures to this JSON file"),
    # ROS free_running mode only (a ros2_control-like driver; sample_time is then the controller's alone):
    "driver.physics_rate": Spec("float", 500.0, minimum=0.0, doc="free_running: the simulated robot's loop rate (Hz)"),
    "driver.joint_state_rate": Spec("float", 200.0, minimum=0.0, doc="free_running: /joint_states rate (Hz)"),
    "driver.wrench_rate": Spec("float", 500.0, minimum=0.0, doc="free_running: wrench rate (Hz)"),
    "driver.joint_state_jitter": Spec(
        "float", 0.0, minimum=0.0, doc="free_running: joint-state sampling instants offset by U[-jitter, +jitter] (s)"
    ),
    "driver.wrench_jitter": Spec(
        "float", 0.0, minimum=0.0, doc="free_running: wrench sampling instants offset by U[-jitter, +jitter] (s)"
    ),
    "driver.seed": Spec("int", 0, minimum=0, doc="free_running: seed of the sampling jitter"),
    "driver.nice": Spec(
        "int",
        -10,
        doc="free_running: change of the simulator's scheduling niceness (negative: first on the CPU, as a "
        "robot's own controller would be; needs the right to, else it runs as it is and says so)",
    ),
    "driver.publish_clock": Spec(
        "bool", False, doc="free_running: publish /clock and stamp in sim time; false: no /clock, system-time stamps"
    ),
    "driver.command_timeout": Spec(
        "float",
        0.04,
        minimum=0.0,
        doc="realtime, free_running: wall seconds without a valid command that count as command loss",
    ),
    "driver.on_command_loss": Spec(
        "str",
        "zero",
        choices=COMMAND_LOSS_ACTIONS,
        doc="realtime, free_running: on command loss apply zero torque (a driver's safety stop) or hold the last",
    ),
}

CONTROLLER_SCHEMA: dict[str, Spec] = {
    "force_gain": Spec("float[]", [0.02], minimum=0.0, doc="K_f (diagonal)"),
    "force_feedback_gain": Spec("float[]", [0.0], minimum=0.0, doc="G_f (diagonal)"),
    "motion_error_gain": Spec("float[]", [50.0], minimum=0.0, doc="D (diagonal)"),
    "position_gain": Spec("float[]", [5000.0], minimum=0.0, doc="K_p (diagonal)"),
    "tracking_gain": Spec("float[]", [500.0, 500.0], minimum=0.0, doc="K_s (diagonal)"),
    "parameter_adaptation_gain": Spec("float[]", [150.0, 150.0, 150.0], minimum=0.0, doc="Gamma_beta"),
    "friction_adaptation_gain": Spec("float[]", [5.0], minimum=0.0, doc="Gamma_mu"),
    "initial_parameters": Spec("float[]", [0.18, 0.18, 1.8], doc="beta_hat(0) (initial_parameters_source = list)"),
    "initial_parameters_source": Spec(
        "str", "list", choices=PARAMETER_SOURCES, doc="beta_hat(0) from initial_parameters, or (urdf) the URDF's own"
    ),
    "estimated_parameters": Spec("bool[]", [True, True, True], doc="beta_E mask; the others are known (beta_R)"),
    "initial_friction": Spec("float[]", [0.0], doc="mu_hat(0)"),
    "parameter_lower_bound": Spec(
        "float[]", [-math.inf] * 3, doc="beta_hat projected onto [lower, upper] after each step of (23); -.inf: none"
    ),
    "parameter_upper_bound": Spec("float[]", [math.inf] * 3, doc="upper bounds of beta_hat; .inf: none"),
    "friction_lower_bound": Spec(
        "float[]", [-math.inf], doc="mu_hat projected onto [lower, upper] after each step of (24); -.inf: none"
    ),
    "friction_upper_bound": Spec("float[]", [math.inf], doc="upper bounds of mu_hat, >= 0; .inf: none"),
    "adaptation": Spec("bool", True, doc="false: estimates stay at their initial values"),
    "friction_compensation": Spec("str", "estimated", choices=tuple(v.value for v in FrictionCompensation)),
    "known_friction": Spec("float[]", [0.2], minimum=0.0, doc="mu used when friction_compensation = known"),
    "sign_at_rest": Spec("str", "zero", choices=tuple(v.value for v in SignAtRest), doc="sgn(0) in Y_mu"),
    "slip_deadband": Spec("float", 0.0, minimum=0.0, doc="sliding speed (m/s) at or below which sgn = sgn(0)"),
    "min_jacobian_singular_value": Spec("float", 1e-6, minimum=0.0),
    "force_filter_cutoff": Spec(
        "float", 0.0, minimum=0.0, doc="first-order low-pass on the measured contact force, cutoff (Hz); 0 = off"
    ),
    # ROS node only (the in-process runner ignores these):
    "required_command_subscribers": Spec("int", 1, minimum=0, doc="ROS: command subscribers needed before t = 0"),
    "required_monitor_subscribers": Spec("int", 0, minimum=0, doc="ROS: ~/estimates, ~/signals subscribers needed"),
    "wrench_skew": Spec(
        "float",
        0.004,
        minimum=0.0,
        doc="ROS: largest |joint-state stamp - wrench stamp| (s) that pairs them; below T, lockstep pairs equal stamps",
    ),
    "max_sample_interval": Spec(
        "float",
        0.02,
        minimum=1e-9,
        doc="ROS (and in-process with sensing drops or delay): (18), (23)-(24) integrate over the measured interval "
        "between computed samples, at most this (s)",
    ),
    "diagnostics_period": Spec("float", 0.25, minimum=0.01, doc="ROS: wall seconds between /diagnostics reports"),
    "state_queue_depth": Spec(
        "int", 100, minimum=1, doc="ROS: /joint_states queue; every message is validated, only the newest computed"
    ),
    # safety (both runners): limits on the command, contact checks, the safe state
    "limits.torque": Spec("float[]", [50.0, 50.0], minimum=0.0, doc="per-joint torque limit (N m)"),
    "limits.torque_action": Spec(
        "str",
        "saturate",
        choices=tuple(v.value for v in TorqueLimitAction),
        doc="a torque beyond the limit: saturate (and count) or stop (safe state)",
    ),
    "limits.torque_rate": Spec("float[]", [0.0, 0.0], minimum=0.0, doc="per-joint torque rate limit (N m/s); 0: none"),
    "limits.contact_force": Spec("float", 100.0, minimum=0.0, doc="largest |lambda| before the safe state (N)"),
    "limits.contact_threshold": Spec(
        "float", 1.0, minimum=0.0, doc="lambda <= -this establishes contact; after that lambda >= 0 is contact loss (N)"
    ),
    "limits.constraint_tolerance": Spec("float", 0.01, minimum=0.0, doc="largest |r_f| off the surface (m)"),
    "safety.safe_torque": Spec(
        "str",
        "zero",
        choices=tuple(v.value for v in SafeTorque),
        doc="the safe state's torque: zero, or gravity (held with the estimated parameters)",
    ),
    "safety.resume_samples": Spec(
        "int", 10, minimum=1, doc="consecutive fault-free samples before control resumes from the safe state"
    ),
    "safety.resume_blend_time": Spec(
        "float",
        1.0,
        minimum=0.0,
        doc="on resuming, the reference starts where the robot is and joins the trajectory over this long (s)",
    ),
    # ROS node only: watchdogs on the inputs (ages on the node's clock; 0: off)
    "watchdog.state_age": Spec("float", 0.05, minimum=0.0, doc="ROS: safe state when no joint state for this long (s)"),
    "watchdog.wrench_age": Spec("float", 0.05, minimum=0.0, doc="ROS: safe state when no wrench for this long (s)"),
    "watchdog.reference_age": Spec(
        "float",
        0.75,
        minimum=0.0,
        doc="ROS: safe state when no /reference for this long (s; the trajectory node sends one each half horizon)",
    ),
    # ROS node only: what a plausible input is (validation before anything reaches the core)
    "validation.max_joint_position": Spec("float", 10.0, minimum=0.0, doc="ROS: largest plausible |q| (rad)"),
    "validation.max_joint_speed": Spec(
        "float", 10.0, minimum=0.0, doc="ROS: largest plausible |dq/dt| (rad/s); bounds q's change between states too"
    ),
    "validation.max_force": Spec("float", 1000.0, minimum=0.0, doc="ROS: the force sensor's range |F| (N)"),
    "validation.max_stamp_lead": Spec(
        "float", 0.05, minimum=0.0, doc="ROS: refuse inputs stamped this far ahead of the node's clock (s); 0: off"
    ),
    "validation.max_stamp_age": Spec(
        "float", 1.0, minimum=0.0, doc="ROS: refuse inputs stamped this far behind the node's clock (s); 0: off"
    ),
}

#: controller parameters that take effect when set at run time (the others need a restart)
RUNTIME_PARAMETERS = frozenset(
    {
        "force_gain",
        "force_feedback_gain",
        "motion_error_gain",
        "position_gain",
        "tracking_gain",
        "parameter_adaptation_gain",
        "friction_adaptation_gain",
        "adaptation",
        "sign_at_rest",
        "slip_deadband",
        "wrench_skew",
        "max_sample_interval",
        "parameter_lower_bound",
        "parameter_upper_bound",
        "friction_lower_bound",
        "friction_upper_bound",
        *(name for name in CONTROLLER_SCHEMA if name.split(".")[0] in ("limits", "safety", "watchdog", "validation")),
    }
)

EXPERIMENT_SCHEMA: dict[str, Spec] = {
    "duration": Spec("float", 10.0, minimum=1e-9, doc="simulated time (s)"),
    "divergence_threshold": Spec("float", 50.0, minimum=0.0, doc="|e_f| (N) that counts as diverged"),
}


def trajectory_schema(shared: dict[str, Any]) -> dict[str, Spec]:
    """Harmonic coefficients per task coordinate; defaults are the paper's r_pd and f_nd."""
    schema: dict[str, Spec] = {
        "start_delay": Spec(
            "float",
            0.0,
            minimum=0.0,
            doc="ROS: the motion starts this long (s) after the first joint state; until then its start is held",
        ),
        "horizon": Spec("float", 1.0, minimum=1e-9, doc="ROS: each /reference message spans this long (s)"),
        "point_stride": Spec("int", 1, minimum=1, doc="ROS: sample times between two points of /reference"),
        "required_subscribers": Spec("int", 1, minimum=0, doc="ROS: /reference subscribers needed before publishing"),
        "max_stamp_lead": Spec(
            "float", 0.05, minimum=0.0, doc="ROS: ignore joint states stamped this far ahead of the node's clock (s)"
        ),
    }
    paper = {
        "motion": (_PAPER_MOTION, [_PAPER_MOTION], [0.5 * math.pi]),
        "force": (-15.0, [5.0], [math.pi]),
    }
    for group, key in (("motion", "task.motion_coordinates"), ("force", "task.constraint_coordinates")):
        offset, amplitudes, frequencies = paper[group]
        for name in shared[key]:
            prefix = f"{group}.{name}."
            schema[prefix + "offset"] = Spec("float", offset)
            schema[prefix + "amplitudes"] = Spec("float[]", amplitudes)
            schema[prefix + "frequencies"] = Spec("float[]", frequencies, doc="rad/s")
            schema[prefix + "phases"] = Spec("float[]", [0.0] * len(amplitudes))
    return schema


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: each node's parameters (shared ones included)."""

    name: str
    plant: dict[str, Any]
    trajectory: dict[str, Any]
    controller: dict[str, Any]
    experiment: dict[str, Any]

    @property
    def sample_time(self) -> float:
        return self.plant["sample_time"]

    @property
    def duration(self) -> float:
        return self.experiment["duration"]


def build_trajectory(params: dict[str, Any]) -> TaskTrajectory:
    def harmonics(group: str, names: list[str]) -> tuple[Harmonics, ...]:
        return tuple(
            Harmonics(
                params[f"{group}.{name}.offset"],
                tuple(params[f"{group}.{name}.amplitudes"]),
                tuple(params[f"{group}.{name}.frequencies"]),
                tuple(params[f"{group}.{name}.phases"]),
            )
            for name in names
        )

    return TaskTrajectory(
        harmonics("motion", params["task.motion_coordinates"]),
        harmonics("force", params["task.constraint_coordinates"]),
    )


def build_plant(
    params: dict[str, Any], model: RobotModel, surface: ConstraintSurface
) -> ConstrainedPlant | MujocoPlant:
    """The plant of ``engine``, on the surface at r_p(0) with the preload's torque (and gravity) held."""
    q0, qd0 = state_on_surface(
        model, surface, np.array(params["initial_motion"]), np.array(params["initial_motion_velocity"]), params["elbow"]
    )
    kin = task_kinematics(model, surface, q0, qd0)
    preload = np.concatenate([params["initial_normal_force"], np.zeros(surface.motion_count)])
    hold = kin.joint_task_jacobian.T @ preload + model.gravity(q0, true_parameters(params, model))
    if params["engine"] == "mujoco":
        from adaptive_force_control.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(
            description=robot_description(params),
            tool_frame=params["robot.tool_frame"],
            plane_point=surface.origin,
            plane_normal=surface.normal,
            friction=params["friction"][0],
            sample_time=params["sample_time"],
            position=q0,
            velocity=qd0,
            initial_torque=hold,
            payload=payload(params),
            locked_joints=locked_joints(params["robot.locked_joints"]),
            gravity=params["robot.gravity"],
            timestep=params["mujoco.timestep"],
            probe_radius=params["mujoco.probe_radius"],
            solref=params["mujoco.solref"],
            solreffriction=params["mujoco.solreffriction"],
            solimp=params["mujoco.solimp"],
            max_lost_contact_steps=params["mujoco.max_lost_contact_steps"],
        )
    return ConstrainedPlant(
        model,
        surface,
        true_parameters(params, model),
        np.array(params["friction"]),
        params["sample_time"],
        params["substeps"],
        q0,
        qd0,
        initial_torque=hold,
        unilateral=params["unilateral_contact"],
        min_singular_value=params["min_jacobian_singular_value"],
    )


def build_sensing(params: dict[str, Any], model: RobotModel, surface: ConstraintSurface) -> SensorChain:
    """The plant's sensor chain (an exact pass-through with the default, all-off, settings)."""
    return SensorChain(settings_from_parameters(params), model.dof, model.position_dimension)


def build_gains(params: dict[str, Any]) -> ControllerGains:
    return ControllerGains(
        force_gain=np.array(params["force_gain"]),
        force_feedback_gain=np.array(params["force_feedback_gain"]),
        motion_error_gain=np.array(params["motion_error_gain"]),
        position_gain=np.array(params["position_gain"]),
        tracking_gain=np.array(params["tracking_gain"]),
        parameter_adaptation_gain=np.array(params["parameter_adaptation_gain"]),
        friction_adaptation_gain=np.array(params["friction_adaptation_gain"]),
    )


def build_safety_limits(params: dict[str, Any]) -> SafetyLimits:
    return SafetyLimits(
        torque=np.array(params["limits.torque"]),
        torque_action=TorqueLimitAction(params["limits.torque_action"]),
        torque_rate=np.array(params["limits.torque_rate"]),
        contact_force=params["limits.contact_force"],
        contact_threshold=params["limits.contact_threshold"],
        constraint_tolerance=params["limits.constraint_tolerance"],
        resume_samples=params["safety.resume_samples"],
    )


def build_input_limits(params: dict[str, Any]) -> InputLimits:
    return InputLimits(
        max_joint_position=params["validation.max_joint_position"],
        max_joint_speed=params["validation.max_joint_speed"],
        max_force=params["validation.max_force"],
        max_stamp_lead=params["validation.max_stamp_lead"],
        max_stamp_age=params["validation.max_stamp_age"],
    )


def build_supervised_controller(
    params: dict[str, Any], model: RobotModel, surface: ConstraintSurface
) -> SupervisedController:
    """The controller under its safety supervisor, as every runner uses it."""
    return SupervisedController(
        build_controller(params, model, surface),
        SafetySupervisor(build_safety_limits(params)),
        model,
        SafeTorque(params["safety.safe_torque"]),
        params["safety.resume_blend_time"],
    )


def apply_runtime_settings(controller: AdaptiveForceMotionController, params: dict[str, Any]) -> None:
    """The RUNTIME_PARAMETERS that live in the controller, from validated ``params`` (between samples)."""
    controller.gains = build_gains(params)
    controller.adaptation = params["adaptation"]
    controller.sign_at_rest = SignAtRest(params["sign_at_rest"])
    controller.slip_deadband = params["slip_deadband"]
    controller.parameter_bounds, controller.friction_bounds = build_estimate_bounds(params)
    # new bounds hold from now on: the estimates are projected onto them at once
    controller.parameter_estimate = project_onto_bounds(
        controller.parameter_estimate, controller.parameter_bounds, controller.estimated_parameters
    )[0]
    controller.friction_estimate = project_onto_bounds(
        controller.friction_estimate, controller.friction_bounds, np.ones(controller.m, dtype=bool)
    )[0]


def apply_supervised_settings(supervised: SupervisedController, params: dict[str, Any]) -> None:
    """The RUNTIME_PARAMETERS of the controller and of its supervisor, from validated ``params``."""
    apply_runtime_settings(supervised.controller, params)
    supervised.supervisor.limits = build_safety_limits(params)
    supervised.safe_kind = SafeTorque(params["safety.safe_torque"])
    supervised.blend_time = params["safety.resume_blend_time"]


def build_estimate_bounds(params: dict[str, Any]) -> tuple[EstimateBounds, EstimateBounds]:
    """The boxes beta_hat and mu_hat are projected onto."""
    return (
        EstimateBounds(np.array(params["parameter_lower_bound"]), np.array(params["parameter_upper_bound"])),
        EstimateBounds(np.array(params["friction_lower_bound"]), np.array(params["friction_upper_bound"])),
    )


def build_controller(
    params: dict[str, Any], model: RobotModel, surface: ConstraintSurface
) -> AdaptiveForceMotionController:
    gains = build_gains(params)
    parameter_bounds, friction_bounds = build_estimate_bounds(params)
    compensation = FrictionCompensation(params["friction_compensation"])
    friction = params["known_friction"] if compensation is FrictionCompensation.KNOWN else params["initial_friction"]
    return AdaptiveForceMotionController(
        model,
        surface,
        gains,
        params["sample_time"],
        initial_estimates(params, model),
        np.array(friction),
        estimated_parameters=np.array(params["estimated_parameters"]),
        friction_compensation=compensation,
        adaptation=params["adaptation"],
        sign_at_rest=SignAtRest(params["sign_at_rest"]),
        slip_deadband=params["slip_deadband"],
        min_singular_value=params["min_jacobian_singular_value"],
        parameter_bounds=parameter_bounds,
        friction_bounds=friction_bounds,
        force_filter=FirstOrderLowPass(params["force_filter_cutoff"]) if params["force_filter_cutoff"] > 0.0 else None,
    )


def _check_lengths(section: str, params: dict[str, Any], expected: dict[str, int]) -> None:
    for name, length in expected.items():
        if len(params[name]) != length:
            raise ConfigError(f"{section}.{name}: expected {length} values, got {len(params[name])}")


def _check_bounds(node: str, params: dict[str, Any], quantity: str, initial: str) -> None:
    """The box of one estimate: no NaN, lower <= upper, the initial estimate inside it."""
    lower_name, upper_name = f"{quantity}_lower_bound", f"{quantity}_upper_bound"
    lower, upper = params[lower_name], params[upper_name]
    for name, values in ((lower_name, lower), (upper_name, upper)):
        if any(math.isnan(value) for value in values):
            raise ConfigError(f"{node}.{name}: a bound cannot be NaN (write -.inf or .inf for none), got {values}")
    for i, (low, high, start) in enumerate(zip(lower, upper, params[initial], strict=True)):
        if low > high:
            raise ConfigError(f"{node}.{lower_name}: entry {i} ({low!r}) is above {upper_name} ({high!r})")
        if not low <= start <= high:
            raise ConfigError(
                f"{node}.{initial}: entry {i} ({start!r}) lies outside [{lower_name}, {upper_name}] = "
                f"[{low!r}, {high!r}]: the projection needs the initial estimate inside its bounds"
            )


def check_node_parameters(node: str, params: dict[str, Any]) -> None:
    """Consistency checks one node can make on its own parameters (list lengths, names)."""
    model, surface = build_model(params), build_surface(params)
    n, m, k = model.dof, surface.constraint_count, model.parameter_count
    if n != surface.dimension or model.position_dimension != surface.position_dimension:
        raise ConfigError(
            f"{node}.surface.type: the robot has {n} end-effector coordinates ({model.position_dimension} of position) "
            f"and a {params['surface.type']} here has {surface.dimension} ({surface.position_dimension} of position)"
        )
    _check_lengths(node, params, {"joints": n})
    _check_lengths(node, params, {"task.constraint_coordinates": m, "task.motion_coordinates": n - m})
    for source in ("parameters_source", "initial_parameters_source"):
        if params.get(source) == "description" and params["robot.model"] != "urdf":
            raise ConfigError(f"{node}.{source}: 'description' needs robot.model urdf (the SCARA has no URDF)")
    if len(set(params["joints"])) != n:
        raise ConfigError(f"{node}.joints: joint names must be distinct, got {params['joints']}")
    if node == PLANT_NODE:
        _check_lengths(
            node,
            params,
            {
                **({"parameters": k} if params["parameters_source"] == "list" else {}),
                "friction": m,
                "initial_motion": n - m,
                "initial_motion_velocity": n - m,
                "initial_normal_force": m,
                "effort_limits": n,
                "sensing.position_bias": n,
                "sensing.force_bias": model.position_dimension,
            },
        )
        if params["elbow"] == "seed":
            _check_lengths(node, params, {"initial_joint_guess": n})
        if params["engine"] == "mujoco" and (params["robot.model"] != "urdf" or params["surface.type"] != "plane"):
            raise ConfigError(
                f"{node}.engine: mujoco simulates a URDF robot on a plane (robot.model urdf, "
                f"surface.type plane), got {params['robot.model']} on a {params['surface.type']}"
            )
        for name in ("sensing.joint_state_drop", "sensing.wrench_drop"):
            if not params[name] < 1.0:
                raise ConfigError(
                    f"{node}.{name}: a drop probability must be in [0, 1) (1 would lose every message), "
                    f"got {params[name]!r}"
                )
        # the free-running driver's rates and jitter (checked in every mode: they are values of the file)
        rates = ("driver.physics_rate", "driver.joint_state_rate", "driver.wrench_rate")
        for name in rates:
            if params[name] <= 0.0:
                raise ConfigError(f"{node}.{name}: must be positive (Hz), got {params[name]!r}")
        for name in rates[1:]:
            if params[name] > params["driver.physics_rate"]:
                raise ConfigError(
                    f"{node}.{name}: {params[name]!r} Hz is above driver.physics_rate "
                    f"({params['driver.physics_rate']!r} Hz): a sensor cannot sample faster than the robot's loop"
                )
            jitter = name.replace("_rate", "_jitter")
            if params[jitter] >= 0.5 / params[name]:
                raise ConfigError(
                    f"{node}.{jitter}: {params[jitter]!r} s must be below half of the {name} "
                    f"period ({0.5 / params[name]:.6g} s), or samples could swap order"
                )
    elif node == CONTROLLER_NODE:
        _check_lengths(
            node,
            params,
            {
                "force_gain": m,
                "force_feedback_gain": m,
                "motion_error_gain": n - m,
                "position_gain": n - m,
                "tracking_gain": n,
                "parameter_adaptation_gain": k,
                "friction_adaptation_gain": m,
                **({"initial_parameters": k} if params["initial_parameters_source"] == "list" else {}),
                "estimated_parameters": k,
                "initial_friction": m,
                "known_friction": m,
                "parameter_lower_bound": k,
                "parameter_upper_bound": k,
                "friction_lower_bound": m,
                "friction_upper_bound": m,
            },
        )
        estimates = {**params, "initial_parameters": initial_estimates(params, model).tolist()}
        _check_bounds(node, estimates, "parameter", "initial_parameters")
        _check_bounds(node, params, "friction", "initial_friction")
        if min(params["friction_upper_bound"]) < 0.0:
            raise ConfigError(
                f"{node}.friction_upper_bound: must be >= 0 (a friction coefficient is not negative), "
                f"got {params['friction_upper_bound']}"
            )
        _check_lengths(node, params, {"limits.torque": n, "limits.torque_rate": n})
        for name in ("motion_error_gain", "position_gain", "tracking_gain"):
            if min(params[name]) <= 0.0:
                raise ConfigError(f"{node}.{name}: must be positive (s.p.d.), got {params[name]}")
    elif node == TRAJECTORY_NODE:
        for group in ("motion", "force"):
            names = params["task.motion_coordinates" if group == "motion" else "task.constraint_coordinates"]
            for name in names:
                prefix = f"{group}.{name}."
                lengths = {len(params[prefix + key]) for key in ("amplitudes", "frequencies", "phases")}
                if len(lengths) != 1:
                    raise ConfigError(
                        f"{node}.{prefix}amplitudes/frequencies/phases: need equal lengths, got "
                        f"{[len(params[prefix + key]) for key in ('amplitudes', 'frequencies', 'phases')]}"
                    )


def validate_node(node: str, values: dict[str, Any], schema: dict[str, Spec]) -> dict[str, Any]:
    """Validate one node's parameters (shared ones included) and check their consistency."""
    params = validate_section(node, values, schema)
    check_node_parameters(node, params)
    return params


def force_coupling_peak(
    model: RobotModel, surface: ConstraintSurface, parameters: np.ndarray, motions: np.ndarray, elbow: str
) -> float:
    """sup lambda_max(M_12 M_22^-1 M_21) of M(r) over the given r_p samples.

    H of (11) is s.p.d. (Property 6) exactly when (I + G_f) K_f^-1 - M_12 M_22^-1 M_21 > 0,
    so for one constraint K_f < (1 + G_f) / this peak. (The proof's sufficient bound
    1 / sup lambda_max(M(r)) is stricter and would reject the paper's K_f = 0.04.)
    """
    m = surface.constraint_count
    peak = 0.0
    for motion in motions:
        q, qd = state_on_surface(model, surface, motion, np.zeros_like(motion), elbow)
        inertia = task_inertia(model, task_kinematics(model, surface, q, qd), parameters)
        coupling = inertia[:m, m:] @ np.linalg.solve(inertia[m:, m:], inertia[m:, :m])
        peak = max(peak, float(np.linalg.eigvalsh(coupling)[-1]))
    return peak


def _check_scenario(scenario: Scenario) -> None:
    """Cross-node checks: the reference stays on the surface, presses, and K_f meets Property 6."""
    peak = _path_coupling_peak(
        json.dumps(scenario.plant, sort_keys=True), json.dumps(scenario.trajectory, sort_keys=True), scenario.duration
    )
    force_gain = np.array(scenario.controller["force_gain"])
    bound = (1.0 + np.array(scenario.controller["force_feedback_gain"])) / peak
    if np.any(force_gain >= bound):
        raise ConfigError(
            f"{CONTROLLER_NODE}.force_gain: K_f = {force_gain.tolist()} is not below Property 6's bound "
            f"{np.round(bound, 4).tolist()} ((1 + G_f) / sup M_12 M_22^-1 M_21 along the reference path, "
            "true parameters): H of (11) would not be positive definite"
        )


@functools.lru_cache(maxsize=64)
def _path_coupling_peak(plant_json: str, trajectory_json: str, duration: float) -> float:
    """The reference path's checks and force_coupling_peak along it, for the plant and trajectory
    parameters (as JSON: the cache key, so that scenarios differing only in controller gains, as
    a sweep's cells do, share one evaluation); raises ConfigError when the path is unusable."""
    plant, trajectory_params = json.loads(plant_json), json.loads(trajectory_json)
    model, surface = build_model(plant), build_surface(plant)
    trajectory = build_trajectory(trajectory_params)
    times = np.linspace(0.0, duration, 401)
    references = [trajectory.at(t) for t in times]
    motions = np.array([ref.motion for ref in references])
    lower, upper = surface.motion_limits()
    if np.any(motions < lower) or np.any(motions > upper):
        raise ConfigError(
            f"{TRAJECTORY_NODE}.motion: r_pd leaves the surface's range [{lower.tolist()}, {upper.tolist()}] "
            f"(reaches {motions.min():.4g} .. {motions.max():.4g} m)"
        )
    forces = np.array([ref.normal_force for ref in references])
    if np.any(forces >= 0.0):
        raise ConfigError(
            f"{TRAJECTORY_NODE}.force: lambda_d must stay negative (pressing on the surface); "
            f"it reaches {forces.max():.4g} N"
        )
    for motion in np.vstack([motions, [plant["initial_motion"]]]):
        try:
            state_on_surface(model, surface, motion, np.zeros_like(motion), plant["elbow"])
        except ValueError as error:
            raise ConfigError(f"{TRAJECTORY_NODE}.motion: r_p = {motion.tolist()} m: {error}") from None
    return force_coupling_peak(model, surface, true_parameters(plant, model), motions[::8], plant["elbow"])


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise ConfigError naming the key on any problem."""
    path = Path(path)
    sections = read_parameter_file(path)
    known = {SHARED_SECTION, PLANT_NODE, TRAJECTORY_NODE, CONTROLLER_NODE, EXPERIMENT_SECTION}
    for name in sections:
        if name not in known:
            raise ConfigError(f"{path}: {name}: unknown section (known: {', '.join(sorted(known))})")
    shared_values = sections.get(SHARED_SECTION, {})
    validate_section(SHARED_SECTION, shared_values, SHARED_SCHEMA)
    shared = {**{k: s.default for k, s in SHARED_SCHEMA.items()}, **shared_values}

    def node(name: str, schema: dict[str, Spec]) -> dict[str, Any]:
        return validate_node(name, {**shared_values, **sections.get(name, {})}, {**SHARED_SCHEMA, **schema})

    scenario = Scenario(
        name=path.stem,
        plant=node(PLANT_NODE, PLANT_SCHEMA),
        trajectory=node(TRAJECTORY_NODE, trajectory_schema(shared)),
        controller=node(CONTROLLER_NODE, CONTROLLER_SCHEMA),
        experiment=validate_section(EXPERIMENT_SECTION, sections.get(EXPERIMENT_SECTION, {}), EXPERIMENT_SCHEMA),
    )
    _check_scenario(scenario)
    return scenario


def override_scenario(scenario: Scenario, changes: dict[str, dict[str, Any]]) -> Scenario:
    """A copy of the scenario with some parameters changed, validated like a file.

    ``changes`` maps "plant", "trajectory", "controller" or "experiment" to {parameter: value}.
    """
    sections = {
        "plant": (PLANT_NODE, PLANT_SCHEMA),
        "trajectory": (TRAJECTORY_NODE, None),
        "controller": (CONTROLLER_NODE, CONTROLLER_SCHEMA),
    }
    updated: dict[str, dict[str, Any]] = {}
    for section, values in changes.items():
        merged = {**getattr(scenario, section), **values}
        if section == "experiment":
            updated[section] = validate_section(EXPERIMENT_SECTION, merged, EXPERIMENT_SCHEMA)
            continue
        if section not in sections:
            raise ConfigError(f"{section}: unknown section (known: plant, trajectory, controller, experiment)")
        node, schema = sections[section]
        schema = trajectory_schema(merged) if schema is None else schema
        updated[section] = validate_node(node, merged, {**SHARED_SCHEMA, **schema})
    result = dataclasses.replace(scenario, **updated)
    _check_scenario(result)
    return result
