"""The simulated plant a plant section describes: its engine on the surface at the initial state,
and its sensor chain."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from adaptive_force_control.configuration.robot_builders import (
    locked_joints,
    payload,
    robot_description,
    true_parameters,
)
from adaptive_force_control.control.task_space import task_kinematics
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.plant_interface import state_on_surface
from adaptive_force_control.plants.rigid_plant import ConstrainedPlant
from adaptive_force_control.sensing.sensor_chain import SensingSettings, SensorChain
from adaptive_force_control.surfaces.surface import ConstraintSurface

if TYPE_CHECKING:
    from adaptive_force_control.plants.mujoco_plant import MujocoPlant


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
    return SensorChain(sensing_settings(params), model.dof, model.position_dimension)


def sensing_settings(params: dict[str, Any]) -> SensingSettings:
    """The ``sensing.`` parameters of a validated plant section."""
    return SensingSettings(
        seed=params["sensing.seed"],
        position_noise=params["sensing.position_noise"],
        velocity_noise=params["sensing.velocity_noise"],
        force_noise=params["sensing.force_noise"],
        position_bias=tuple(params["sensing.position_bias"]),
        force_bias=tuple(params["sensing.force_bias"]),
        delay=params["sensing.delay"],
        joint_state_drop=params["sensing.joint_state_drop"],
        wrench_drop=params["sensing.wrench_drop"],
        tare_at_start=params["sensing.tare_at_start"],
    )
