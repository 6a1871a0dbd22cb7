"""Two-dimensional Coulomb friction of the rigid plant.

With more than one motion coordinate (a spatial arm on a plane, sphere or cylinder: one
constraint, the contact point sliding in two dimensions, the tool free to turn) friction
is two-dimensional Coulomb friction, F_t = -mu |lambda| v_t / |v_t|, along the contact
point's own tangential velocity v_t. Its direction is held over each substep (taken at the
substep's start: an O(h) error in the direction where the path curves, which ``substeps``
reduces; re-evaluating it at every RK4 stage makes the velocity chatter around zero
instead of stopping). The stick-slip model:
  - sliding stops when the velocity along the held direction reaches zero, an event
    located inside the substep as in the one-coordinate case, or when the speed falls
    below ``stick_speed``: the tangential velocity is then removed (the remaining joint
    motion, e.g. the tool turning, is kept);
  - while stuck the contact point is held by two more constraint rows (its tangential
    position coordinates do not move) and the static tangential force they need is
    compared with the cone mu |lambda| at every substep;
  - it slides off when that force leaves the cone, in the direction d for which the
    tangential acceleration under sliding friction -mu |lambda| d points along d (found by
    fixed-point iteration from the static force's direction).
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.plants.constrained_system import ConstrainedSystem

_ONSET_ITERATIONS = 8


class SpatialFriction:
    """The rigid plant's steps under 2-D friction: held, sliding, stopping or sliding off.

    Part of ConstrainedPlant (which provides the model, surface, parameters, friction, state and
    the one-coordinate machinery: _solve, _rk4, _locate_reversal, projections and checks).
    """

    def _sliding_direction(self, task_jacobian: np.ndarray, xd: np.ndarray, slip: np.ndarray) -> np.ndarray:
        """Unit direction of dr_p/dt when the contact point slides, else ``slip`` (the onset direction)."""
        tangential_speed = float(np.linalg.norm(xd[: self.surface.position_dimension]))
        if tangential_speed == 0.0:
            return slip
        motion_velocity = task_jacobian[self.surface.constraint_count :] @ xd
        return motion_velocity / np.linalg.norm(motion_velocity)

    def _holding_rows(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows of J_q (and d/dt) that hold the contact point: r_f and its tangential r_p entries; J, J_x."""
        model, surface = self.model, self.surface
        held = surface.position_dimension
        jacobian = model.jacobian(q)
        x = model.forward_kinematics(q)
        task_jacobian = surface.task_jacobian(x)
        rows = task_jacobian[:held] @ jacobian
        rows_dot = surface.task_jacobian_dot(x, jacobian @ qd)[:held] @ jacobian + task_jacobian[
            :held
        ] @ model.jacobian_dot(q, qd)
        return rows, rows_dot, jacobian, task_jacobian

    def _solve_stuck(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """qdd with the contact point held, the Cartesian contact force F and lambda (2-D friction, stuck)."""
        held = self.surface.position_dimension
        rows, rows_dot, _, task_jacobian = self._holding_rows(q, qd)
        inertia_inverse = small_linalg.inverse(self.model.inertia(q, self.parameters))
        system = ConstrainedSystem.of(inertia_inverse, rows.T, rows, -rows_dot @ qd)
        qdd, multipliers = system.solve(self.torque - self.model.bias_forces(q, qd, self.parameters))
        force = task_jacobian[:held].T @ multipliers
        return qdd, force, self.surface.normal_force(self.model.forward_kinematics(q), force)

    def _release_direction(self, q: np.ndarray, qd: np.ndarray, static_force: np.ndarray) -> np.ndarray:
        """Slip direction at the onset of 2-D sliding: d with the tangential acceleration along d."""
        m, held = self.surface.constraint_count, self.surface.position_dimension
        x = self.model.forward_kinematics(q)
        task_jacobian = self.surface.task_jacobian(x)
        normals = task_jacobian[:m]
        tangential = static_force - normals.T @ self.surface.normal_force(x, static_force)
        direction = tangential[:held] / np.linalg.norm(tangential[:held])
        for _ in range(_ONSET_ITERATIONS):
            slip = self._motion_direction(task_jacobian, direction)
            qdd, _, _ = self._solve(q, qd, slip)
            acceleration = (self.model.jacobian(q) @ qdd)[:held]
            acceleration -= normals[:, :held].T @ (normals[:, :held] @ acceleration)
            size = float(np.linalg.norm(acceleration))
            if size == 0.0:
                break
            direction = acceleration / size
        return self._motion_direction(task_jacobian, direction)

    def _motion_direction(self, task_jacobian: np.ndarray, cartesian_direction: np.ndarray) -> np.ndarray:
        """Unit dr_p for the contact point moving along ``cartesian_direction`` (orientation still)."""
        m, held = self.surface.constraint_count, self.surface.position_dimension
        motion = task_jacobian[m:, :held] @ cartesian_direction
        return motion / np.linalg.norm(motion)

    def _spatial_substep(self, start: float, h: float) -> None:
        """One substep under 2-D friction: held, sliding, stopping or sliding off (module docstring)."""
        if self._stuck(self.slip):
            _, force, normal = self._solve_stuck(self.q, self.qd)
            self._check_contact(normal)
            if self._inside_cone(force, normal):
                self._hold(h)
                return
            self.slip = self._release_direction(self.q, self.qd, force)
        direction = self._tangential_direction(self.q, self.qd, self.slip)

        def along(q: np.ndarray, qd: np.ndarray) -> float:
            return float((self.model.jacobian(q) @ qd)[: self.surface.position_dimension] @ direction)

        q, qd, normal = self._rk4(self.q, self.qd, self.slip, h)
        self._check_contact(normal)
        if along(q, qd) < 0.0:
            crossing = self._locate_reversal(h, along)
            q, qd, _ = self._rk4(self.q, self.qd, self.slip, crossing)
            self.q, _ = self._project_position(q)
            self.qd = self._project_velocity(self._holding_rows(self.q, qd)[0], qd)
            self.reversals.append(start + crossing)
            self.slip = self._spatial_slip_at_rest(self.q, self.qd)
            if self._stuck(self.slip):
                self._hold(h - crossing)
                return
            q, qd, _ = self._rk4(self.q, self.qd, self.slip, h - crossing)
        self.q, rows = self._project_position(q)
        self.qd = self._project_velocity(rows, qd)
        velocity = self.model.jacobian(self.q) @ self.qd
        if float(np.linalg.norm(velocity[: self.surface.position_dimension])) < self.stick_speed:
            self.qd = self._project_velocity(self._holding_rows(self.q, self.qd)[0], self.qd)
            self.reversals.append(start + h)
            self.slip = self._spatial_slip_at_rest(self.q, self.qd)
        else:
            task_jacobian = self.surface.task_jacobian(self.model.forward_kinematics(self.q))
            self.slip = self._sliding_direction(task_jacobian, velocity, self.slip)

    def _hold(self, duration: float) -> None:
        """Advance with the contact point held (stuck) for ``duration``."""
        q, qd = self._rk4_stuck(self.q, self.qd, duration)
        self.q, _ = self._project_position(q)
        self.qd = self._project_velocity(self._holding_rows(self.q, qd)[0], qd)

    def _tangential_direction(self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> np.ndarray:
        """The contact point's velocity, or (at rest) the Cartesian direction of ``slip``."""
        held = self.surface.position_dimension
        velocity = (self.model.jacobian(q) @ qd)[:held]
        if velocity.any():
            return velocity
        task_jacobian = self.surface.task_jacobian(self.model.forward_kinematics(q))
        m = self.surface.constraint_count
        return small_linalg.solve(task_jacobian, np.concatenate([np.zeros(m), slip]))[:held]

    def _inside_cone(self, force: np.ndarray, normal: np.ndarray) -> bool:
        """|F_t| <= mu |lambda| for the contact force F (one constraint)."""
        x = self.model.forward_kinematics(self.q)
        normals = self.surface.task_jacobian(x)[: self.surface.constraint_count]
        tangential = (force - normals.T @ normal)[: self.surface.position_dimension]
        return float(np.linalg.norm(tangential)) <= float(np.sum(self.friction * np.abs(normal)))

    def _spatial_slip_at_rest(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Zero (stuck) when the static force lies in the cone, else the direction it slides off in."""
        _, force, normal = self._solve_stuck(q, qd)
        if self._inside_cone(force, normal):
            return np.zeros(self.surface.motion_count)
        return self._release_direction(q, qd, force)

    def _rk4_stuck(self, q: np.ndarray, qd: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length h with the contact point held."""
        k1v = self._solve_stuck(q, qd)[0]
        k2q = qd + 0.5 * h * k1v
        k2v = self._solve_stuck(q + 0.5 * h * qd, k2q)[0]
        k3q = qd + 0.5 * h * k2v
        k3v = self._solve_stuck(q + 0.5 * h * k2q, k3q)[0]
        k4q = qd + h * k3v
        k4v = self._solve_stuck(q + h * k3q, k4q)[0]
        return (
            q + (h / 6.0) * (qd + 2.0 * k2q + 2.0 * k3q + k4q),
            qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )
