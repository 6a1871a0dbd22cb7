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

With more than one motion coordinate (a spatial arm on a plane, sphere or cylinder) friction
is two-dimensional Coulomb friction with a stick-slip model of its own (``spatial_friction``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from adaptive_force_control import small_linalg
from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants.constrained_system import ConstrainedSystem, StageDynamics
from adaptive_force_control.plants.plant_interface import ContactLostError, PlantMeasurement, WorkspaceError
from adaptive_force_control.plants.spatial_friction import SpatialFriction
from adaptive_force_control.surfaces.surface import ConstraintSurface

#: lambda above this (N) means the surface would have to pull on the end effector
CONTACT_RELEASE_TOLERANCE = 1e-9
_EVENT_TOLERANCE = 1e-13
_MAX_EVENT_ITERATIONS = 60
_PROJECTION_TOLERANCE = 1e-15
_MAX_PROJECTION_ITERATIONS = 3


class ConstrainedPlant(SpatialFriction):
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
        stick_speed: float = 1e-6,
    ):
        """``stick_speed``: tangential speed (m/s) below which 2-D sliding stops (see the module docstring)."""
        if sample_time <= 0.0:
            raise ValueError(f"sample_time must be positive, got {sample_time}")
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.model = model
        self.surface = surface
        self.parameters = np.asarray(parameters, dtype=float)
        self.friction = np.asarray(friction, dtype=float)
        self._has_friction = bool(np.any(self.friction != 0.0))
        #: friction along the contact point's own velocity (2-D), else the one-coordinate event model
        self._spatial_friction = self._has_friction and surface.motion_count > 1
        if self._spatial_friction and surface.constraint_count != 1:
            raise ValueError(
                "Coulomb friction with more than one motion coordinate is simulated for one contact "
                f"(one constraint); this surface has {surface.constraint_count}"
            )
        if model.dof != surface.dimension or model.position_dimension != surface.position_dimension:
            raise ValueError(
                f"the robot's {model.dof} end-effector coordinates ({model.position_dimension} of position) do not "
                f"match the surface's {surface.dimension} ({surface.position_dimension} of position)"
            )
        self.stick_speed = float(stick_speed)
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
        self._stage: StageDynamics | None = None  # see _solve
        self._geometry_memo: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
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
        """qdd, lambda and the contact-force directions (D^T + W diag mu) while sliding, under self.torque.

        The torque-free part is kept for the last state: measure() and the first RK4 stage of the
        next step() evaluate the same state (the same arrays) under two torques.
        """
        stage = self._stage
        if stage is None or stage.q is not q or stage.qd is not qd or stage.slip is not slip:
            stage = self._stage = self._stage_dynamics(q, qd, slip)
        qdd, normal = stage.system.solve(self.torque - stage.bias)
        if self._has_friction and not self.unilateral:
            pulling = normal > 0.0
            if pulling.any():
                # (3) is written for pressing contact (lambda < 0); a bilateral contact that pulls
                # still has friction mu |lambda| against the motion, so flip those columns.
                stage = stage.with_friction_sign(np.where(pulling, -1.0, 1.0))
                qdd, normal = stage.system.solve(self.torque - stage.bias)
        return qdd, normal, stage.force_directions

    def _stage_dynamics(self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> StageDynamics:
        model, surface = self.model, self.surface
        m = surface.constraint_count
        x, jacobian, jacobian_dot = model.kinematics(q, qd)
        _, task_jacobian, task_jacobian_dot = surface.task_frame(x, jacobian @ qd)
        normals = task_jacobian[:m]
        constraint_rows_dot = task_jacobian_dot[:m] @ jacobian + normals @ jacobian_dot
        friction = surface.friction_directions(x, slip, task_jacobian) * self.friction if self._has_friction else 0.0
        force_directions = normals.T + friction
        system = ConstrainedSystem.of(
            small_linalg.inverse(model.inertia(q, self.parameters)),
            jacobian.T @ force_directions,
            normals @ jacobian,
            -constraint_rows_dot @ qd,
        )
        bias = model.bias_forces(q, qd, self.parameters)
        return StageDynamics(q, qd, slip, bias, jacobian, normals, friction, force_directions, system)

    def _static_force(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cartesian contact force, lambda and tangential force holding the robot at rest."""
        jacobian = self.model.jacobian(q)
        force = small_linalg.solve(jacobian.T, self.torque - self.model.gravity(q, self.parameters))
        x = self.model.forward_kinematics(q)
        normal = self.surface.normal_force(x, force)
        normals = self.surface.task_jacobian(x)[: self.surface.constraint_count]
        return force, normal, force - normals.T @ normal

    def _contact_force(self, q: np.ndarray, qd: np.ndarray, slip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._stuck(slip) and self._spatial_friction:
            _, force, normal = self._solve_stuck(q, qd)
        elif self._stuck(slip):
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
        if self._spatial_friction:
            self._spatial_substep(start, h)
            return
        if self._stuck(self.slip):
            self.slip = self._slip_at_rest(self.q)
            if self._stuck(self.slip):
                self._check_contact(self._static_force(self.q)[1])
                return
        q, qd, normal = self._rk4(self.q, self.qd, self.slip, h)
        self._check_contact(normal)
        if self._has_friction and float(self.motion_velocity(q, qd) @ self.slip) < 0.0:
            crossing = self._locate_reversal(h, lambda q, qd: float(self.motion_velocity(q, qd) @ self.slip))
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

    def _locate_reversal(self, h: float, speed_along: Callable[[np.ndarray, np.ndarray], float]) -> float:
        """Time inside the substep at which the sliding velocity, ``speed_along`` the slip, reaches zero (Illinois)."""

        def along_slip(duration: float) -> float:
            q, qd, _ = self._rk4(self.q, self.qd, self.slip, duration)
            return speed_along(q, qd)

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
        if self._spatial_friction:
            velocity = self.model.jacobian(self.q) @ self.qd
            if np.linalg.norm(velocity[: self.surface.position_dimension]) == 0.0:
                return self._spatial_slip_at_rest(self.q, self.qd)
            return self._sliding_direction(
                self.surface.task_jacobian(self.model.forward_kinematics(self.q)), velocity, np.zeros(0)
            )
        motion_velocity = self.motion_velocity(self.q, self.qd)
        speed = float(np.linalg.norm(motion_velocity))
        if speed == 0.0 or not self._has_friction:
            return self._slip_at_rest(self.q)
        return motion_velocity / speed

    # ------------------------------------------------------------ constraint and checks
    def _geometry(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """r(q) and J_q = J_x J at a configuration; kept for the last q (compared by identity),
        which the projection at the end of a step and the configuration check share."""
        memo = self._geometry_memo
        if memo is not None and memo[0] is q:
            return memo[1]
        x = self.model.forward_kinematics(q)
        geometry = self.surface.task_coordinates(x), self.surface.task_jacobian(x) @ self.model.jacobian(q)
        self._geometry_memo = (q, geometry)
        return geometry

    def _constraint_rows(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self.surface.constraint_count
        r, jq = self._geometry(q)
        return r[:m], jq[:m]

    def _project_position(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Newton projection of q onto Phi(x(q)) = 0, and the constraint rows J_qf there.

        Records the drift it removed.
        """
        phi, rows = self._constraint_rows(q)
        self.max_constraint_drift = max(self.max_constraint_drift, float(np.abs(phi).max()))
        for _ in range(_MAX_PROJECTION_ITERATIONS):
            if float(np.abs(phi).max()) <= _PROJECTION_TOLERANCE:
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
        if (normal > CONTACT_RELEASE_TOLERANCE).any():
            raise ContactLostError(
                self.time,
                f"contact force lambda = {np.round(normal, 6).tolist()} N would pull the end effector "
                "off the surface (lambda must stay <= 0; negative presses)",
            )

    def _check_configuration(self) -> None:
        r, jq = self._geometry(self.q)
        smallest = small_linalg.smallest_singular_value(jq)
        if smallest < self.min_singular_value:
            raise SingularJacobianError(
                f"t = {self.time:.4f} s: J_q is singular at q = {np.round(self.q, 6).tolist()} "
                f"(smallest singular value {smallest:.3g})"
            )
        motion = r[self.surface.constraint_count :]
        if (motion < self._lower).any() or (motion > self._upper).any():
            raise WorkspaceError(
                self.time,
                f"motion coordinates r_p = {np.round(motion, 6).tolist()} m left the surface's range "
                f"[{self._lower.tolist()}, {self._upper.tolist()}]",
            )
