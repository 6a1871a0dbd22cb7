"""The adaptive controller's parameters (``adaptive_controller``): gains of (22)-(24), the estimates
and their bounds, friction compensation, limits and the safe state, the inputs' validation and
watchdogs, and which of them can change at run time."""

from __future__ import annotations

import math
from typing import Any

from adaptive_force_control.configuration.checks import check_bounds, check_lengths
from adaptive_force_control.configuration.parameters import ConfigError, Spec
from adaptive_force_control.configuration.realtime_schema import REALTIME_SCHEMA, check_realtime
from adaptive_force_control.configuration.robot_builders import PARAMETER_SOURCES, initial_estimates
from adaptive_force_control.configuration.shared_schema import SHARED_SCHEMA
from adaptive_force_control.control.controller import FrictionCompensation, SignAtRest
from adaptive_force_control.control.safety import SafeTorque, TorqueLimitAction
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface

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
    "watchdog.wait_for_reference": Spec(
        "bool",
        False,
        doc="ROS, lockstep only: a joint state waits for a /reference that covers it, however late, with no reference "
        "watchdog (neither its age nor the end of the horizon); the lockstep simulator waits for every command, so "
        "the run does not depend on the trajectory node's speed. Never on a robot",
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
    # ROS node only: the real-time process (docs/realtime.md); fixed while the node runs
    **REALTIME_SCHEMA,
}

#: every parameter the controller node has: the shared ones and its own
CONTROLLER_NODE_SCHEMA: dict[str, Spec] = {**SHARED_SCHEMA, **CONTROLLER_SCHEMA}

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


def check_controller(node: str, params: dict[str, Any], model: RobotModel, surface: ConstraintSurface) -> None:
    """What the controller's own parameters must agree on: list lengths, bounds, positive gains."""
    n, m, k = model.dof, surface.constraint_count, model.parameter_count
    check_lengths(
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
    check_bounds(node, estimates, "parameter", "initial_parameters")
    check_bounds(node, params, "friction", "initial_friction")
    if min(params["friction_upper_bound"]) < 0.0:
        raise ConfigError(
            f"{node}.friction_upper_bound: must be >= 0 (a friction coefficient is not negative), "
            f"got {params['friction_upper_bound']}"
        )
    check_lengths(node, params, {"limits.torque": n, "limits.torque_rate": n})
    check_realtime(node, params)
    for name in ("motion_error_gain", "position_gain", "tracking_gain"):
        if min(params[name]) <= 0.0:
            raise ConfigError(f"{node}.{name}: must be positive (s.p.d.), got {params[name]}")
