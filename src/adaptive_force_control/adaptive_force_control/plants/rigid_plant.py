"""Sampled-data simulation of the rigid robot in contact with the surface.

The true dynamics are integrated in joint space, independently of the task-space form
the controller uses: eq. (1) with the interaction force (3),

    M(q) qdd + C(q, qd) qd + g(q) + J^T (D^T + W diag(mu)) lambda = tau,
    d2/dt2 Phi(x(q)) = J_qf qdd + dJ_qf/dt qd = 0,

solved together for qdd and lambda at every RK4 stage (with Coulomb friction the contact
force enters both rows, so it is not a separate step). The torque is held over each
sample; the contact force reported for sample k is evaluated at t_k with the previous
torque, i.e. just before the new torque is applied.

Coulomb friction at velocity reversal is resolved as an event, not by the sign of a
floating-point velocity: when the sliding velocity crosses zero inside a substep the
crossing time is located, the velocity is set to exactly zero, and the plant either
sticks (if the static force needed lies inside the friction cone) or slides off in the
one direction consistent with the resulting acceleration. While stuck the state is at
rest and the stick condition is re-tested at every substep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.surfaces.surface import ConstraintSurface

#: lambda above this (N) means the surface would have to pull on the end effector
CONTACT_RELEASE_TOLERANCE = 1e-9
_EVENT_TOLERANCE = 1e-13
_MAX_EVENT_ITERATIONS = 60
_PROJECTION_TOLERANCE = 1e-15
_MAX_PROJECTION_ITERATIONS = 3


class PlantFaultError(RuntimeError):
    """The simulated run cannot continue; ``time`` says when."""

    def __init__(self, time: float, message: str):
        super().__init__(f"t = {time:.4f} s: {message}")
        self.time = time


class ContactLostError(PlantFaultError):
    """The contact force changed sign: the end effector would leave the surface."""


class WorkspaceError(PlantFaultError):
    """The end effector left the part of the surface the run is defined on."""


@dataclass(frozen=True)
class PlantMeasurement:
    """What the sensors report at one sample (SI units)."""

    time: float
    position: np.ndarray  # q
    velocity: np.ndarray  # dq/dt
    contact_force: np.ndarray  # F of (3), Cartesian, exerted by the robot on the surface
    normal_force: np.ndarray  # lambda
    applied_torque: np.ndarray  # torque held over the previous sample


def state_on_surface(
    model: RobotModel,
    surface: ConstraintSurface,
    motion_coordinates: np.ndarray,
    motion_velocity: np.ndarray,
    elbow: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint position and velocity with r_f = 0, r_p and dr_p/dt as given."""
    x = surface.point(np.asarray(motion_coordinates, dtype=float))
    q = model.inverse_kinematics(x, elbow)
    jq = surface.task_jacobian(x) @ model.jacobian(q)
    rd = np.concatenate([np.zeros(surface.constraint_count), np.asarray(motion_velocity, dtype=float)])
    return q, small_linalg.solve(jq, rd)


class ConstrainedPlant:
    """The rigid robot on the rigid surface, advanced one sample at a time."""

    def __init__(
        self,
        model: RobotModel,
        surface: ConstraintSurface,
        parameters: np.ndarray,
        friction: np.ndarray,
        sample_time: float,
        substeps: int,
        position: np.ndarray,
        velocity: np.ndarray,
        initial_torque: np.ndarray | None = None,
        unilateral: bool = True,
        min_singular_value: float = 1e-3,
    ):
        if sample_time <= 0.0:
            raise ValueError(f"sample_time must be positive, got {sample_time}")
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.model = model
        self.surface = surface
        self.parameters = np.asarray(parameters, dtype=float)
        self.friction = np.asarray(friction, dtype=float)
        self._has_friction = bool(np.any(self.friction != 0.0))
        if surface.motion_count != 1 and self._has_friction:
            raise ValueError(
                "Coulomb friction is simulated for surfaces with one motion coordinate; "
                f"this surface has {surface.motion_count}"
            )
        self.sample_time = float(sample_time)
        self.substeps = int(substeps)
        self.unilateral = unilateral
        self.min_singular_value = min_singular_value
        self.time = 0.0
        self.samples = 0
        self.q = np.asarray(position, dtype=float).copy()
        self.qd = np.asarray(velocity, dtype=float).copy()
        self.torque = np.zeros(model.dof) if initial_torque is None else np.asarray(initial_torque, dtype=float)
        self.max_constraint_drift = 0.0
        self.reversals: list[float] = []  # times the sliding velocity reached zero (with friction)
        self._lower, self._upper = surface.motion_limits()
        self._check_configuration()
        self.slip = self._slip_from_state()

    # ----------------------------------------------------------------- public interface
    def measure(self) -> PlantMeasurement:
        """Sensor readings at the current sample, under the torque still being held."""
        force, normal = self._contact_force(self.q, self.qd, self.slip)
        return PlantMeasurement(self.time, self.q.copy(), self.qd.copy(), force, normal, self.torque.copy())

    def step(self, torque: np.ndarray, samples: int = 1) -> None:
        """Hold ``torque`` for ``samples`` sample times (in ``substeps`` RK4 steps) and advance."""
        self.torque = np.asarray(torque, dtype=float).copy()
        h = samples * self.sample_time / self.substeps
        for index in range(self.substeps):
            self._substep(self.time + index * h, h)
        self.samples += samples
        self.time = self.samples * self.sample_time
        self._check_configuration()

    def kinetic_energy(self) -> float:
        """0.5 qd^T M(q) qd with the true parameters."""
        return 0.5 * float(self.qd @ self.model.inertia(self.q, self.parameters) @ self.qd)

    def motion_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dr_p/dt at a joint state."""
        jacobian = self.model.jacobian(q)
        x = self.model.forward_kinematics(q)
        m = self.surface.constraint_count
        return (self.surface.task_jacobian(x)[m:] @ jacobian) @ qd

    # ----------------------------------------------------------------------- dynamics
    def _solve(self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """qdd, lambda and the contact-force directions (D^T + W diag mu) while sliding."""
        model, surface = self.model, self.surface
        n, m = model.dof, surface.constraint_count
        jacobian = model.jacobian(q)
        x = model.forward_kinematics(q)
        xd = jacobian @ qd
        task_jacobian = surface.task_jacobian(x)
        constraint_rows = task_jacobian[:m] @ jacobian
        constraint_rows_dot = surface.task_jacobian_dot(x, xd)[:m] @ jacobian + task_jacobian[:m] @ model.jacobian_dot(
            q, qd
        )
        friction = surface.friction_directions(x, slip) * self.friction
        force_directions = task_jacobian[:m].T + friction
        system = np.zeros((n + m, n + m))
        system[:n, :n] = model.inertia(q, self.parameters)
        system[:n, n:] = jacobian.T @ force_directions
        system[n:, :n] = constraint_rows
        rhs = np.empty(n + m)
        rhs[:n] = self.torque - model.coriolis(q, qd, self.parameters) @ qd - model.gravity(q, self.parameters)
        rhs[n:] = -constraint_rows_dot @ qd
        solution = np.linalg.solve(system, rhs)
        pulling = solution[n:] > 0.0
        if self._has_friction and not self.unilateral and pulling.any():
            # (3) is written for pressing contact (lambda < 0); a bilateral contact that pulls
            # still has friction mu |lambda| against the motion, so flip those columns.
            force_directions = task_jacobian[:m].T + friction * np.where(pulling, -1.0, 1.0)
            system[:n, n:] = jacobian.T @ force_directions
            solution = np.linalg.solve(system, rhs)
        return solution[:n], solution[n:], force_directions

    def _static_force(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cartesian contact force, lambda and tangential force holding the robot at rest."""
        jacobian = self.model.jacobian(q)
        force = small_linalg.solve(jacobian.T, self.torque - self.model.gravity(q, self.parameters))
        x = self.model.forward_kinematics(q)
        normal = self.surface.normal_force(x, force)
        normals = self.surface.task_jacobian(x)[: self.surface.constraint_count]
        return force, normal, force - normals.T @ normal

    def _contact_force(self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._stuck(slip):
            force, normal, _ = self._static_force(q)
        else:
            _, normal, directions = self._solve(q, qd, slip)
            force = directions @ normal
        return force, normal

    def _stuck(self, slip: np.ndarray) -> bool:
        return self._has_friction and not slip.any()

    def _rk4(
        self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray, h: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One classical RK4 step of length h; also returns lambda at the step's start."""
        k1v, normal, _ = self._solve(q, qd, slip)
        k2q = qd + 0.5 * h * k1v
        k2v = self._solve(q + 0.5 * h * qd, k2q, slip)[0]
        k3q = qd + 0.5 * h * k2v
        k3v = self._solve(q + 0.5 * h * k2q, k3q, slip)[0]
        k4q = qd + h * k3v
        k4v = self._solve(q + h * k3q, k4q, slip)[0]
        return (
            q + (h / 6.0) * (qd + 2.0 * k2q + 2.0 * k3q + k4q),
            qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            normal,
        )

    def _substep(self, start: float, h: float) -> None:
        if self._stuck(self.slip):
            self.slip = self._slip_at_rest(self.q)
            if self._stuck(self.slip):
                self._check_contact(self._static_force(self.q)[1])
                return
        q, qd, normal = self._rk4(self.q, self.qd, self.slip, h)
        self._check_contact(normal)
        if self._has_friction and float(self.motion_velocity(q, qd) @ self.slip) < 0.0:
            crossing = self._locate_reversal(h)
            q, qd, _ = self._rk4(self.q, self.qd, self.slip, crossing)
            q, _ = self._project_position(q)
            qd = np.zeros_like(qd)
            self.reversals.append(start + crossing)
            self.q, self.qd = q, qd
            self.slip = self._slip_at_rest(q)
            if not self._stuck(self.slip):
                q, qd, _ = self._rk4(q, qd, self.slip, h - crossing)
        self.q, rows = self._project_position(q)
        self.qd = self._project_velocity(rows, qd)

    def _locate_reversal(self, h: float) -> float:
        """Time inside the substep at which the sliding velocity reaches zero (Illinois method)."""

        def along_slip(duration: float) -> float:
            q, qd, _ = self._rk4(self.q, self.qd, self.slip, duration)
            return float(self.motion_velocity(q, qd) @ self.slip)

        a, b = 0.0, h
        fa, fb = along_slip(a), along_slip(b)
        side = 0
        for _ in range(_MAX_EVENT_ITERATIONS):
            c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
            if not min(a, b) < c < max(a, b):
                c = 0.5 * (a + b)
            fc = along_slip(c)
            if abs(fc) < _EVENT_TOLERANCE or abs(b - a) < _EVENT_TOLERANCE:
                return c
            if fc * fb < 0.0:
                a, fa = b, fb
                side = 0
            else:
                if side == 1:
                    fa *= 0.5
                side = 1
            b, fb = c, fc
        return c

    def _slip_at_rest(self, q: np.ndarray) -> np.ndarray:
        """Sliding direction starting from rest: stick inside the friction cone, else slide."""
        zero = np.zeros(self.surface.motion_count)
        if not self._has_friction:
            return zero
        _, normal, tangential = self._static_force(q)
        if np.linalg.norm(tangential) <= float(np.sum(self.friction * np.abs(normal))):
            return zero
        qd = np.zeros_like(q)
        for direction in (1.0, -1.0):
            slip = np.array([direction])
            qdd, _, _ = self._solve(q, qd, slip)
            if float(self.motion_velocity(q, qdd) @ slip) > 0.0:
                return slip
        return zero

    def _slip_from_state(self) -> np.ndarray:
        """Sliding direction of the initial state (zero without friction, where it plays no part)."""
        motion_velocity = self.motion_velocity(self.q, self.qd)
        speed = float(np.linalg.norm(motion_velocity))
        if speed == 0.0 or not self._has_friction:
            return self._slip_at_rest(self.q)
        return motion_velocity / speed

    # ------------------------------------------------------------ constraint and checks
    def _constraint_rows(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = self.model.forward_kinematics(q)
        m = self.surface.constraint_count
        return self.surface.task_coordinates(x)[:m], self.surface.task_jacobian(x)[:m] @ self.model.jacobian(q)

    def _project_position(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Newton projection of q onto Phi(x(q)) = 0, and the constraint rows J_qf there.

        Records the drift it removed.
        """
        phi, rows = self._constraint_rows(q)
        self.max_constraint_drift = max(self.max_constraint_drift, float(np.max(np.abs(phi))))
        for _ in range(_MAX_PROJECTION_ITERATIONS):
            if float(np.max(np.abs(phi))) <= _PROJECTION_TOLERANCE:
                break
            q = q - rows.T @ small_linalg.solve(rows @ rows.T, phi)
            phi, rows = self._constraint_rows(q)
        return q, rows

    @staticmethod
    def _project_velocity(rows: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """qd with its component across the constraint (J_qf qd) removed."""
        return qd - rows.T @ small_linalg.solve(rows @ rows.T, rows @ qd)

    def _check_contact(self, normal: np.ndarray) -> None:
        if not self.unilateral:
            return
        if np.any(normal > CONTACT_RELEASE_TOLERANCE):
            raise ContactLostError(
                self.time,
                f"contact force lambda = {np.round(normal, 6).tolist()} N would pull the end effector "
                "off the surface (lambda must stay <= 0; negative presses)",
            )

    def _check_configuration(self) -> None:
        x = self.model.forward_kinematics(self.q)
        jq = self.surface.task_jacobian(x) @ self.model.jacobian(self.q)
        smallest = small_linalg.smallest_singular_value(jq)
        if smallest < self.min_singular_value:
            raise SingularJacobianError(
                f"t = {self.time:.4f} s: J_q is singular at q = {np.round(self.q, 6).tolist()} "
                f"(smallest singular value {smallest:.3g})"
            )
        motion = self.surface.task_coordinates(x)[self.surface.constraint_count :]
        if np.any(motion < self._lower) or np.any(motion > self._upper):
            raise WorkspaceError(
                self.time,
                f"motion coordinates r_p = {np.round(motion, 6).tolist()} m left the surface's range "
                f"[{self._lower.tolist()}, {self._upper.tolist()}]",
            )
