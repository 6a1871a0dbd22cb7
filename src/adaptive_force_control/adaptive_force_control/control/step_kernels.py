"""The controller's step, compiled: law (22), the rates (18), (23)-(24) and their projected Euler step.

The controller (control.controller) keeps its configuration and state in flat float64 arrays
that these kernels read and update; see ``StepLayout`` for the order of their entries. For a
model with a kernel kind (the SCARA) ``controller_step`` is the whole sample in one compiled
call; for a model without one ``step_front`` and ``step_back`` do the algebra around the model's own x, J,
dJ/dt and its two regressor evaluations; for a URDF arm (pinocchio) ``frame_step_front`` and
``frame_step_back`` also do the algebra around pinocchio's terms (models.urdf_kernels), so that
Python only makes pinocchio's calls between them (control.split_step).

Sizes: n joints and task coordinates, m constraints, p = n - m motion coordinates, k parameters.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.compiled import kernel
from adaptive_force_control.control.estimates import project_in_place
from adaptive_force_control.control.task_space_kernels import (
    assembled_parameter_regressor,
    friction_regressor,
    joint_regressor_arguments,
    parameter_regressor_arguments,
    slip_direction,
    task_terms,
)
from adaptive_force_control.models.model_kernels import model_kinematics, model_regressor
from adaptive_force_control.models.urdf_kernels import combined_regressor, regressor_arguments, tool_terms
from adaptive_force_control.surfaces.surface_kernels import normal_component

#: friction compensation modes (control.controller.FrictionCompensation) as the kernels see them
ESTIMATED, KNOWN, MEASURED = 0, 1, 2
#: entries of the settings array before the estimated-parameter mask (k entries)
SETTINGS_HEAD = 5  # mode, adaptation, hold the last slip at rest, slip deadband, min singular value
#: flags at the end of the memory array
MEMORY_FLAGS = 4  # rates pending, beta rate pending, mu rate pending, frozen
#: entries of the output array: torque, lambda, r_f, e_f, int e_f, r_p, dr_p, e_p, de_p, s, beta_hat,
#: mu_hat, slip, T_r, J_q^-1 (row major), then status (1 regular, 0 J_q singular) and sigma_min bound
OUTPUT_SIZES = ("n", "m", "m", "m", "m", "p", "p", "p", "p", "n", "k", "m", "p", "n", "nn", "1", "1")


@kernel
def _integrate(memory: np.ndarray, counts: np.ndarray, bounds: np.ndarray, settings: np.ndarray, interval: float):
    """Forward Euler of the pending rates over ``interval``: (18)'s integral, (23), (24), projected."""
    k = settings.shape[0] - SETTINGS_HEAD
    m = counts.shape[0] - k
    flags = memory.shape[0] - MEMORY_FLAGS
    if memory[flags] == 0.0:
        return
    memory[flags] = 0.0
    pending = 2 * m + k
    for i in range(m):
        memory[i] = memory[i] + interval * memory[pending + i]
    if memory[flags + 3] != 0.0:
        return
    if memory[flags + 1] != 0.0:
        for i in range(m, m + k):
            memory[i] = memory[i] + interval * memory[pending + i]
        project_in_place(memory[m : m + k], bounds[:k], bounds[k : 2 * k], settings[SETTINGS_HEAD:], counts[:k])
    if memory[flags + 2] != 0.0:
        for i in range(m + k, 2 * m + k):
            memory[i] = memory[i] + interval * memory[pending + i]
        always = np.ones(m)
        project_in_place(memory[m + k : 2 * m + k], bounds[2 * k : 2 * k + m], bounds[2 * k + m :], always, counts[k:])


@kernel
def _put(out: np.ndarray, at: int, entry: np.ndarray) -> int:
    """out[at : at + len(entry)] = entry; the index after it."""
    out[at : at + entry.shape[0]] = entry
    return at + entry.shape[0]


@kernel
def step_front(
    surface_kind: int,
    surface_params: np.ndarray,
    x: np.ndarray,
    jacobian: np.ndarray,
    jacobian_dot: np.ndarray,
    qd: np.ndarray,
    force: np.ndarray,
    ref_motion: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    ref_normal_force: np.ndarray,
    gains: np.ndarray,
    settings: np.ndarray,
    bounds: np.ndarray,
    memory: np.ndarray,
    counts: np.ndarray,
    interval: float,
) -> tuple:
    """The pending Euler step, then (4)-(6), (18)-(19), slip and friction, up to the two regressors.

    Returns (out, regular, jq, jq_inv, friction_torque, y_mu, (u, w) of both row blocks of Y_beta
    as joint-space a_q, w_q). ``out`` is the output array (OUTPUT_SIZES) with the regressor-free
    entries filled; when ``regular`` is false only its status and sigma entries are meaningful.
    """
    _integrate(memory, counts, bounds, settings, interval)
    n = qd.shape[0]
    m = ref_normal_force.shape[0]
    p = n - m
    k = settings.shape[0] - SETTINGS_HEAD
    out = np.zeros(3 * n + 5 * m + 5 * p + k + n * n + 2)
    _, r, rd, task_jacobian, jq, jq_inv, jq_dot, regular, smallest = task_terms(
        surface_kind, surface_params, x, jacobian, jacobian_dot, qd, settings[4]
    )
    size = out.shape[0]
    out[size - 2] = 1.0 if regular else 0.0
    out[size - 1] = smallest
    empty = np.zeros(n)
    if not regular:
        return out, False, jq, jq_inv, empty, np.zeros((n, m)), empty, empty, empty, empty
    normal_force = normal_component(task_jacobian[:m], force)
    # (18) s = [K_f int e_f; de_p + D e_p], (19) reference velocity and acceleration, written into out
    at_s = n + 4 * m + 4 * p
    s = out[at_s : at_s + n]
    z_r = np.empty(n)
    z_v = np.empty(n)
    for i in range(m):
        out[n + i] = normal_force[i]
        out[n + m + i] = r[i]
        out[n + 2 * m + i] = normal_force[i] - ref_normal_force[i]
        out[n + 3 * m + i] = memory[i]
        s[i] = gains[i] * memory[i]
        z_r[i] = -s[i]
        z_v[i] = gains[i] * ref_normal_force[i]
    for j in range(p):
        motion_error = r[m + j] - ref_motion[j]
        motion_error_rate = rd[m + j] - ref_velocity[j]
        gain = gains[2 * m + j]
        out[n + 4 * m + j] = r[m + j]
        out[n + 4 * m + p + j] = rd[m + j]
        out[n + 4 * m + 2 * p + j] = motion_error
        out[n + 4 * m + 3 * p + j] = motion_error_rate
        s[m + j] = motion_error_rate + gain * motion_error
        z_r[m + j] = ref_velocity[j] - gain * motion_error
        z_v[m + j] = ref_acceleration[j] - gain * motion_error_rate
    force_gain = gains[:m]
    u1, w1, u2, w2 = parameter_regressor_arguments(z_r, z_v, force_gain, normal_force)
    a1, v1 = joint_regressor_arguments(jq_inv, jq_dot, u1, w1)
    a2, v2 = joint_regressor_arguments(jq_inv, jq_dot, u2, w2)
    # slip: sgn(dr_p), or the last sliding direction at rest when asked to hold it
    last = memory.shape[0] - MEMORY_FLAGS - p
    slip = slip_direction(rd[m:], settings[3])
    sliding = False
    for j in range(p):
        sliding = sliding or slip[j] != 0.0
    if sliding:
        memory[last : last + p] = slip
    elif settings[2] != 0.0:
        slip = memory[last : last + p].copy()
    task_jacobian_inv = small_linalg.matmul(jacobian, jq_inv)
    if settings[0] == MEASURED:
        # (35): B lambda = J_x^-T F_t, with F_t the tangential part of the measured force.
        tangential = force - small_linalg.matvec_transposed(task_jacobian[:m], normal_force)
        friction_torque = small_linalg.matvec_transposed(task_jacobian_inv, tangential)
        y_mu = np.zeros((n, m))
    else:
        y_mu = friction_regressor(surface_kind, surface_params, x, slip, task_jacobian, task_jacobian_inv, normal_force)
        friction_torque = small_linalg.matvec(y_mu, memory[m + k : 2 * m + k])
    at = _put(out, at_s + n, memory[m : m + k])
    at = _put(out, at, memory[m + k : 2 * m + k])
    at = _put(out, at, slip)
    at += n
    for i in range(n):
        for j in range(n):
            out[at + n * i + j] = jq_inv[i, j]
    return out, True, jq, jq_inv, friction_torque, y_mu, a1, v1, a2, v2


@kernel
def step_back(
    out: np.ndarray,
    jq: np.ndarray,
    jq_inv: np.ndarray,
    friction_torque: np.ndarray,
    y_mu: np.ndarray,
    motion_rows: np.ndarray,
    other_rows: np.ndarray,
    ref_normal_force: np.ndarray,
    gains: np.ndarray,
    settings: np.ndarray,
    memory: np.ndarray,
) -> np.ndarray:
    """Y_beta (15) from the two joint-space regressors, law (22), tau = J_q^T T_r, the rates kept."""
    n = jq.shape[0]
    m = ref_normal_force.shape[0]
    p = n - m
    k = settings.shape[0] - SETTINGS_HEAD
    normal_force = out[n : n + m]
    force_error = out[n + 2 * m : n + 3 * m]
    motion_error = out[n + 4 * m + 2 * p : n + 4 * m + 3 * p]
    s = out[n + 4 * m + 4 * p : 2 * n + 4 * m + 4 * p]
    beta = memory[m : m + k]
    feedback_gain = gains[m : 2 * m]
    position_gain = gains[2 * m + p : 2 * m + 2 * p]
    tracking_gain = gains[2 * m + 2 * p : 2 * m + 2 * p + n]
    y_beta = assembled_parameter_regressor(jq_inv, motion_rows, other_rows, m)
    # (22): T_r = [(I + G_f) lambda_d; 0] + Y_beta beta_hat + Y_mu mu_hat - G_bar_f lambda - K_bar_p e_p - K_s s
    task_torque = small_linalg.matvec(y_beta, beta) + friction_torque - tracking_gain * s
    task_torque[:m] += (1.0 + feedback_gain) * ref_normal_force - feedback_gain * normal_force
    task_torque[m:] -= position_gain * motion_error
    out[:n] = small_linalg.matvec_transposed(jq, task_torque)
    at = 2 * n + 5 * m + 5 * p + k
    out[at : at + n] = task_torque
    # the rates of this sample, integrated at the start of the next one: (18), (23), (24)
    flags = memory.shape[0] - MEMORY_FLAGS
    pending = 2 * m + k
    memory[pending : pending + m] = force_error
    memory[flags] = 1.0
    adaptation = settings[1] != 0.0
    memory[flags + 1] = 1.0 if adaptation else 0.0
    memory[flags + 2] = 1.0 if adaptation and settings[0] == ESTIMATED else 0.0
    if adaptation:
        beta_rate = -gains[2 * m + 2 * p + n : 2 * m + 2 * p + n + k] * small_linalg.matvec_transposed(y_beta, s)
        for i in range(k):
            memory[pending + m + i] = beta_rate[i] if settings[SETTINGS_HEAD + i] != 0.0 else 0.0
        if settings[0] == ESTIMATED:
            mu_gain = gains[2 * m + 2 * p + n + k :]
            memory[pending + m + k : pending + 2 * m + k] = -mu_gain * small_linalg.matvec_transposed(y_mu, s)
    return out


@kernel
def frame_step_front(
    pose: bool,
    reference_transposed: np.ndarray,
    translation: np.ndarray,
    rotation: np.ndarray,
    frame_jacobian: np.ndarray,
    frame_jacobian_dot: np.ndarray,
    surface_kind: int,
    surface_params: np.ndarray,
    qd: np.ndarray,
    force: np.ndarray,
    ref_motion: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    ref_normal_force: np.ndarray,
    gains: np.ndarray,
    settings: np.ndarray,
    bounds: np.ndarray,
    memory: np.ndarray,
    counts: np.ndarray,
    interval: float,
) -> tuple:
    """step_front for a URDF arm from its tool frame's pinocchio terms (urdf_kernels.tool_terms gives x, J,
    dJ/dt), with the arguments of pinocchio's regressor calls for both row blocks of Y_beta (15).

    Returns (out, regular, jq, jq_inv, friction_torque, y_mu, motion, other), ``motion`` and ``other``
    urdf_kernels.regressor_arguments' (polarized, 4 s, qd + s w, 4 s a, qd - s w) of each block.
    """
    x, jacobian, jacobian_dot = tool_terms(
        pose, reference_transposed, translation, rotation, frame_jacobian, frame_jacobian_dot, qd, True
    )
    out, regular, jq, jq_inv, friction_torque, y_mu, a1, v1, a2, v2 = step_front(
        surface_kind,
        surface_params,
        x,
        jacobian,
        jacobian_dot,
        qd,
        force,
        ref_motion,
        ref_velocity,
        ref_acceleration,
        ref_normal_force,
        gains,
        settings,
        bounds,
        memory,
        counts,
        interval,
    )
    motion = regressor_arguments(qd, a1, v1)
    other = regressor_arguments(qd, a2, v2)
    return out, regular, jq, jq_inv, friction_torque, y_mu, motion, other


@kernel
def frame_step_back(
    out: np.ndarray,
    jq: np.ndarray,
    jq_inv: np.ndarray,
    friction_torque: np.ndarray,
    y_mu: np.ndarray,
    motion_terms: tuple,
    other_terms: tuple,
    parameter_map: np.ndarray,
    ref_normal_force: np.ndarray,
    gains: np.ndarray,
    settings: np.ndarray,
    memory: np.ndarray,
) -> np.ndarray:
    """step_back from pinocchio's regressors: each ``*_terms`` is (Y_plus, Y_minus, 4 s) of one row block
    (urdf_dynamics.JointSpaceDynamics.regressor_terms), combined by urdf_kernels.combined_regressor."""
    motion_rows = combined_regressor(motion_terms[0], motion_terms[1], motion_terms[2], parameter_map)
    other_rows = combined_regressor(other_terms[0], other_terms[1], other_terms[2], parameter_map)
    return step_back(
        out, jq, jq_inv, friction_torque, y_mu, motion_rows, other_rows, ref_normal_force, gains, settings, memory
    )


@kernel
def controller_step(
    model_kind: int,
    model_params: np.ndarray,
    surface_kind: int,
    surface_params: np.ndarray,
    inputs: np.ndarray,
    gains: np.ndarray,
    settings: np.ndarray,
    bounds: np.ndarray,
    memory: np.ndarray,
    counts: np.ndarray,
    interval: float,
) -> np.ndarray:
    """One whole sample for a model with a kernel kind: step_front, both regressors, step_back.

    ``inputs`` = [q (n), qd (n), F (n), r_pd (p), dr_pd (p), d2r_pd (p), lambda_d (m)]: one array, so
    that the call from Python types one argument instead of seven.
    """
    k = settings.shape[0] - SETTINGS_HEAD
    m = counts.shape[0] - k
    p = memory.shape[0] - MEMORY_FLAGS - 4 * m - 2 * k
    n = m + p
    q, qd, force = inputs[:n], inputs[n : 2 * n], inputs[2 * n : 3 * n]
    ref_motion, ref_velocity = inputs[3 * n : 3 * n + p], inputs[3 * n + p : 3 * n + 2 * p]
    ref_acceleration, ref_normal_force = inputs[3 * n + 2 * p : 3 * n + 3 * p], inputs[3 * n + 3 * p :]
    x, jacobian, jacobian_dot = model_kinematics(model_kind, model_params, q, qd)
    out, regular, jq, jq_inv, friction_torque, y_mu, a1, v1, a2, v2 = step_front(
        surface_kind,
        surface_params,
        x,
        jacobian,
        jacobian_dot,
        qd,
        force,
        ref_motion,
        ref_velocity,
        ref_acceleration,
        ref_normal_force,
        gains,
        settings,
        bounds,
        memory,
        counts,
        interval,
    )
    if not regular:
        return out
    motion_rows = model_regressor(model_kind, model_params, q, qd, a1, v1, True)
    other_rows = model_regressor(model_kind, model_params, q, qd, a2, v2, True)
    return step_back(
        out, jq, jq_inv, friction_torque, y_mu, motion_rows, other_rows, ref_normal_force, gains, settings, memory
    )
