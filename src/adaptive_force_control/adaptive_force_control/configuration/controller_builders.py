"""The controller a controller section describes: the law (22)-(24) with its gains, estimates and
bounds, under its safety supervisor; the inputs' limits; run-time settings applied between samples."""

from __future__ import annotations

from typing import Any

import numpy as np

from adaptive_force_control.configuration.robot_builders import build_model, build_surface, initial_estimates
from adaptive_force_control.control.control_loop import WATCHED_INPUTS, ControlLoop, InputTopics, LoopSettings
from adaptive_force_control.control.controller import (
    AdaptiveForceMotionController,
    ControllerGains,
    FrictionCompensation,
    SignAtRest,
)
from adaptive_force_control.control.estimates import EstimateBounds, project_onto_bounds
from adaptive_force_control.control.force_filter import FirstOrderLowPass
from adaptive_force_control.control.input_validation import InputLimits
from adaptive_force_control.control.safety import SafeTorque, SafetyLimits, SafetySupervisor, TorqueLimitAction
from adaptive_force_control.control.supervised_control import SupervisedController
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface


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


def build_loop_settings(params: dict[str, Any]) -> LoopSettings:
    """The control loop's names, frames, timing rule, input limits and watchdogs."""
    return LoopSettings(
        joints=tuple(params["joints"]),
        constraints=tuple(params["task.constraint_coordinates"]),
        motions=tuple(params["task.motion_coordinates"]),
        sample_time=params["sample_time"],
        task_frame=params["task.frame_id"],
        sensor_frame=params["sensor.frame_id"],
        sensor_mounting_angle=params["sensor.mounting_angle"],
        wrench_skew=params["wrench_skew"],
        max_sample_interval=params["max_sample_interval"],
        input_limits=build_input_limits(params),
        contact_force_limit=params["limits.contact_force"],
        watchdog_ages={key: params[key] for _, key in WATCHED_INPUTS},
        wait_for_reference=params["watchdog.wait_for_reference"],
    )


def build_control_loop(params: dict[str, Any], topics: InputTopics | None = None) -> ControlLoop:
    """The controller's loop of validated controller parameters: its own model, surface and supervised law."""
    model, surface = build_model(params), build_surface(params)
    supervised = build_supervised_controller(params, model, surface)
    return ControlLoop(supervised, surface, build_loop_settings(params), topics or InputTopics())
