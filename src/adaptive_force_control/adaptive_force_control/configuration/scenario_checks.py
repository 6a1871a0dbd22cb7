"""Checks across the nodes of a scenario: the reference path stays on the surface and presses, and
the controller's K_f meets Property 6 along it with the plant's true parameters."""

from __future__ import annotations

import functools
import json
from typing import TYPE_CHECKING

import numpy as np

from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, TRAJECTORY_NODE
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import build_model, build_surface, true_parameters
from adaptive_force_control.configuration.trajectory_builders import build_trajectory
from adaptive_force_control.control.property6 import force_coupling_peak
from adaptive_force_control.plants.plant_interface import state_on_surface

if TYPE_CHECKING:
    from adaptive_force_control.configuration.scenario import Scenario


def check_scenario(scenario: Scenario) -> None:
    """Cross-node checks: the reference stays on the surface, presses, and K_f meets Property 6."""
    peak = path_coupling_peak(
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
def path_coupling_peak(plant_json: str, trajectory_json: str, duration: float) -> float:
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
    states = (
        state_on_surface(model, surface, motion, np.zeros_like(motion), plant["elbow"]) for motion in motions[::8]
    )
    return force_coupling_peak(model, surface, true_parameters(plant, model), states)
