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

The physics is compiled (``constrained_motion``, ``spatial_friction``, ``rigid_sample``): one
compiled call advances a whole sample. This class holds the state, checks its inputs and turns
what the compiled sample reports into the plant's faults.
"""

from __future__ import annotations

import numpy as np

from adaptive_force_control.control.task_space import SingularJacobianError
from adaptive_force_control.models.robot_model import RobotModel
from adaptive_force_control.plants import rigid_sample
from adaptive_force_control.plants.plant_interface import ContactLostError, PlantMeasurement, WorkspaceError
from adaptive_force_control.plants.stage_terms import PYTHON_MODEL, PlantConstants, memo_buffer, register
from adaptive_force_control.surfaces.surface import ConstraintSurface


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
        stick_speed: float = 1e-6,
    ):
        """``stick_speed``: tangential speed (m/s) below which 2-D sliding stops (see spatial_friction)."""
        if sample_time <= 0.0:
            raise ValueError(f"sample_time must be positive, got {sample_time}")
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.model = model
        self.surface = surface
        self.parameters = np.asarray(parameters, dtype=float)
        self.friction = np.asarray(friction, dtype=float)
        if self.parameters.shape != (model.parameter_count,) or self.friction.shape != (surface.constraint_count,):
            raise ValueError(
                f"need {model.parameter_count} parameters and {surface.constraint_count} friction coefficients, "
                f"got {self.parameters.shape} and {self.friction.shape}"
            )
        has_friction = bool(np.any(self.friction != 0.0))
        #: friction along the contact point's own velocity (2-D), else the one-coordinate event model
        spatial = has_friction and surface.motion_count > 1
        if spatial and surface.constraint_count != 1:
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
        self.unilateral = bool(unilateral)
        self.min_singular_value = float(min_singular_value)
        self.time = 0.0
        self.samples = 0
        self.q = np.array(position, dtype=float)
        self.qd = np.array(velocity, dtype=float)
        self.torque = np.zeros(model.dof) if initial_torque is None else np.array(initial_torque, dtype=float)
        if self.q.shape != (model.dof,) or self.qd.shape != (model.dof,) or self.torque.shape != (model.dof,):
            raise ValueError(
                f"position, velocity and torque need {model.dof} entries, got "
                f"{self.q.shape}, {self.qd.shape} and {self.torque.shape}"
            )
        lower, upper = surface.motion_limits()
        kind = model.kernel_kind
        self._constants = PlantConstants(
            PYTHON_MODEL if kind is None else int(kind),
            np.asarray(model.kernel_parameters, dtype=float),
            int(surface.kernel_kind),
            np.asarray(surface.kernel_parameters, dtype=float),
            register(self, model, self.parameters) if kind is None else 0,
            self.parameters,
            self.friction,
            has_friction,
            spatial,
            self.unilateral,
            self.stick_speed,
            surface.constraint_count,
            surface.position_dimension,
            np.asarray(lower, dtype=float),
            np.asarray(upper, dtype=float),
            self.min_singular_value,
            memo_buffer(model.dof),
        )
        #: what the compiled entry points take (a plain tuple, see stage_terms.constants_of)
        self._raw = tuple(self._constants)
        self._drift = np.zeros(1)
        #: the compiled sample's record of reversal times: count, then up to two per substep
        self._reversal_record = np.zeros(1 + 2 * self.substeps)
        self._report = np.zeros(surface.constraint_count)
        self.reversals: list[float] = []  # times the sliding velocity reached zero (with friction)
        self._check(rigid_sample.configuration_fault(self._raw, self.q))
        self.slip = rigid_sample.initial_slip(self._raw, self.q, self.qd, self.torque)
        self._warm_up()

    def _warm_up(self) -> None:
        """Load the sample's kernels from numba's cache (or compile them) now, not at the first step or
        measurement: one measurement and one zero-length sample, on copies of the state."""
        rigid_sample.contact_force(self._raw, self.q, self.qd, self.slip, self.torque)
        rigid_sample.advance(
            self._raw,
            self.q.copy(),
            self.qd.copy(),
            self.slip.copy(),
            self.torque.copy(),
            self.time,
            0.0,
            self.substeps,
            np.zeros(1),
            np.zeros_like(self._reversal_record),
            np.zeros_like(self._report),
        )

    @property
    def max_constraint_drift(self) -> float:
        """The largest |Phi| the projections removed so far."""
        return float(self._drift[0])

    # ----------------------------------------------------------------- public interface
    def measure(self) -> PlantMeasurement:
        """Sensor readings at the current sample, under the torque still being held."""
        force, normal = rigid_sample.contact_force(self._raw, self.q, self.qd, self.slip, self.torque)
        return PlantMeasurement(self.time, self.q.copy(), self.qd.copy(), force, normal, self.torque.copy())

    def step(self, torque: np.ndarray, samples: int = 1) -> None:
        """Hold ``torque`` for ``samples`` sample times (in ``substeps`` RK4 steps) and advance."""
        torque = np.array(torque, dtype=float)
        if torque.shape != self.q.shape:
            raise ValueError(f"torque needs {self.q.shape[0]} entries, got shape {torque.shape}")
        self.torque = torque
        # fresh arrays: the compiled sample updates them in place, and a caller may hold the old ones
        self.q, self.qd, self.slip = self.q.copy(), self.qd.copy(), self.slip.copy()
        status = rigid_sample.advance(
            self._raw,
            self.q,
            self.qd,
            self.slip,
            self.torque,
            self.time,
            samples * self.sample_time,
            self.substeps,
            self._drift,
            self._reversal_record,
            self._report,
        )
        count = int(self._reversal_record[0])
        if count:
            self.reversals.extend(self._reversal_record[1 : 1 + count].tolist())
            self._reversal_record[0] = 0.0
        if status == rigid_sample.CONTACT_LOST:
            raise ContactLostError(
                self.time,
                f"contact force lambda = {np.round(self._report, 6).tolist()} N would pull the end effector "
                "off the surface (lambda must stay <= 0; negative presses)",
            )
        self.samples += samples
        self.time = self.samples * self.sample_time
        self._check(status)

    def kinetic_energy(self) -> float:
        """0.5 qd^T M(q) qd with the true parameters."""
        return 0.5 * float(self.qd @ self.model.inertia(self.q, self.parameters) @ self.qd)

    def motion_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dr_p/dt at a joint state."""
        return rigid_sample.motion_velocity_at(self._raw, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))

    def _check(self, status: int) -> None:
        """Raise the fault the configuration check reported (SINGULAR, WORKSPACE), if any."""
        if status == rigid_sample.SINGULAR:
            smallest = rigid_sample.configuration(self._raw, self.q)[0]
            raise SingularJacobianError(
                f"t = {self.time:.4f} s: J_q is singular at q = {np.round(self.q, 6).tolist()} "
                f"(smallest singular value {smallest:.3g})"
            )
        if status == rigid_sample.WORKSPACE:
            motion = rigid_sample.configuration(self._raw, self.q)[1]
            lower, upper = self._constants.lower, self._constants.upper
            raise WorkspaceError(
                self.time,
                f"motion coordinates r_p = {np.round(motion, 6).tolist()} m left the surface's range "
                f"[{lower.tolist()}, {upper.tolist()}]",
            )
