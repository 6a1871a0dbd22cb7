"""The plant simulator's parameters (``plant_sim``): the true robot and surface, the engine, the
initial state, the sensor chain, and the ROS node's modes (lockstep, real time, free-running driver)."""

from __future__ import annotations

from typing import Any

from adaptive_force_control.configuration.checks import check_lengths
from adaptive_force_control.configuration.parameters import ConfigError, Spec
from adaptive_force_control.configuration.realtime_schema import check_fifo_priority
from adaptive_force_control.configuration.robot_builders import PARAMETER_SOURCES, PLANT_ENGINES
from adaptive_force_control.configuration.shared_schema import PAPER_MOTION, SHARED_SCHEMA
from adaptive_force_control.models.robot_model import ELBOW_BRANCHES, RobotModel
from adaptive_force_control.plants.mujoco_settings import (
    DEFAULT_MAX_LOST_CONTACT_STEPS,
    DEFAULT_PROBE_RADIUS,
    DEFAULT_SOLIMP,
    DEFAULT_SOLREF,
    DEFAULT_SOLREFFRICTION,
    DEFAULT_TIMESTEP,
)
from adaptive_force_control.simulation.driver_timing import COMMAND_LOSS_ACTIONS
from adaptive_force_control.surfaces.surface import ConstraintSurface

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
    "initial_motion": Spec("float[]", [2.0 * PAPER_MOTION], doc="r_p(0) (m)"),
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
    "driver.priority": Spec(
        "int",
        0,
        minimum=0,
        doc="realtime, free_running: SCHED_FIFO priority of the simulator's threads from t = 0, as a robot's "
        "own controller runs (ros2_control's loop: 50); 0: off (driver.nice applies); refused: a warning "
        "naming the limit, and it runs as it is",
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

#: every parameter the plant simulator node has: the shared ones and its own
PLANT_NODE_SCHEMA: dict[str, Spec] = {**SHARED_SCHEMA, **PLANT_SCHEMA}


def check_plant(node: str, params: dict[str, Any], model: RobotModel, surface: ConstraintSurface) -> None:
    """What the plant's own parameters must agree on: list lengths, the engine, drops, driver rates."""
    n, m, k = model.dof, surface.constraint_count, model.parameter_count
    check_lengths(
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
        check_lengths(node, params, {"initial_joint_guess": n})
    check_fifo_priority(node, params, "driver.priority")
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
