"""A second, independent plant: a URDF arm whose tool presses on a plane, simulated by MuJoCo.

The arm's links, joints and inertias come from the URDF; MuJoCo adds a torque motor on every
joint, a small probe sphere whose centre is the tool point, and a plane placed one probe
radius below the constraint plane, so that the tool point lies on the plane while the probe
touches it. Contact is MuJoCo's soft contact with an elliptic Coulomb cone (condim 3): the
probe penetrates a little (see ``docs/mujoco_plant.md`` for the measured numbers) and can hop
off when sliding fast on a stiff contact.

The interface matches :class:`~adaptive_force_control.plants.rigid_plant.ConstrainedPlant`:
``measure()`` reports the state and the contact force at the current sample under the torque
still held, ``step(torque, samples)`` holds a new torque for ``samples`` sample times.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from adaptive_force_control.models.payload import Payload
from adaptive_force_control.plants.mujoco_settings import (
    DEFAULT_MAX_LOST_CONTACT_STEPS,
    DEFAULT_PROBE_RADIUS,
    DEFAULT_SOLIMP,
    DEFAULT_SOLREF,
    DEFAULT_SOLREFFRICTION,
    DEFAULT_TIMESTEP,
)
from adaptive_force_control.plants.plant_interface import ContactLostError, PlantFaultError, PlantMeasurement

#: the arms this plant serves have x = [p; theta] with six entries, one joint each
JOINT_COUNT = 6

_INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
_CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
_STATE_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADCTRL),
]
_PLANE_NAME = "constraint_plane"
_PROBE_NAME = "tool_probe"
_PAYLOAD_NAME = "payload"


def urdf_for_mujoco(description: str) -> str:
    """The URDF without <visual>/<collision> (MuJoCo would look for meshes), keeping fixed links as bodies."""
    root = ET.fromstring(description)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for element in root.findall("mujoco"):
        root.remove(element)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="true")
    return ET.tostring(root, encoding="unicode")


def _unit(vector: Sequence[float], name: str) -> np.ndarray:
    array = np.asarray(vector, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite 3-vector, got {vector!r}")
    norm = float(np.linalg.norm(array))
    if norm == 0.0:
        raise ValueError(f"{name} must not be zero")
    return array / norm


def _quat_z_to(direction: np.ndarray) -> np.ndarray:
    """A unit quaternion (w, x, y, z) turning the z axis onto ``direction``."""
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, direction)
    return quat


def _drop_mimic_constraints(spec: mujoco.MjSpec, locked: set[str]) -> None:
    """Remove the joint couplings (URDF <mimic>) among locked joints; refuse one tying a locked to a free joint."""
    for equality in list(spec.equalities):
        coupled = {equality.name1, equality.name2} - {""}
        if equality.type != mujoco.mjtEq.mjEQ_JOINT or not coupled & locked:
            continue
        if not coupled <= locked:
            raise ValueError(f"joints {sorted(coupled)} are coupled (URDF <mimic>): lock all of them or none")
        spec.delete(equality)


def _lock_joint(spec: mujoco.MjSpec, name: str, value: float) -> None:
    """Replace a hinge or slide joint by the fixed pose it has at ``value`` (rad or m)."""
    joint = spec.joint(name)
    if joint is None:
        raise ValueError(f"locked joint {name!r} is not in the URDF")
    body = joint.parent
    axis = _unit(joint.axis, f"axis of joint {name!r}")
    body_rotation = np.zeros(9)
    mujoco.mju_quat2Mat(body_rotation, np.asarray(body.quat, dtype=float))
    body_rotation = body_rotation.reshape(3, 3)
    if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, value)
        turn_matrix = np.zeros(9)
        mujoco.mju_quat2Mat(turn_matrix, turn)
        anchor = np.asarray(joint.pos, dtype=float)
        body.pos = np.asarray(body.pos, dtype=float) + body_rotation @ (anchor - turn_matrix.reshape(3, 3) @ anchor)
        rotated = np.zeros(4)
        mujoco.mju_mulQuat(rotated, np.asarray(body.quat, dtype=float), turn)
        body.quat = rotated
    elif joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.asarray(body.pos, dtype=float) + body_rotation @ (value * axis)
    else:
        raise ValueError(f"joint {name!r} is neither revolute nor prismatic and cannot be locked")
    spec.delete(joint)


class MujocoPlant:
    """A 6-joint URDF arm whose tool point presses on a plane, advanced one sample at a time in MuJoCo.

    Joint order is the URDF's kinematic-tree order (the same as pinocchio's). Forces are in N,
    lengths in m, the plane's normal points to the free side.

    Contact parameters (defaults measured in docs/mujoco_plant.md):
      timestep: physics step (s); ``sample_time`` must be an integer multiple of it.
      probe_radius: radius of the sphere at the tool point (m).
      solref, solimp: MuJoCo's soft-contact time constant and damping ratio, and impedance, of
        the probe-plane contact (normal direction).
      solreffriction: the same reference for the friction directions; softer than the normal one,
        else the probe hops while sliding (MuJoCo's elliptic cone lifts a sliding contact in
        proportion to the friction rows' damping).
      cone, condim: friction cone ("elliptic" follows Coulomb's law in every direction) and
        contact dimension (3: normal force and 2-D friction).
      noslip_iterations: MuJoCo's post-solver that removes slip creep while sticking.
      integrator: "Euler" (semi-implicit), "implicitfast", "implicit" or "RK4".
      max_lost_contact_steps: ContactLostError after more than this many consecutive physics
        steps without a probe contact (0: on the first such step).
    """

    def __init__(
        self,
        *,
        description: str,
        tool_frame: str,
        plane_point: Sequence[float],
        plane_normal: Sequence[float],
        friction: float,
        sample_time: float,
        position: Sequence[float],
        velocity: Sequence[float],
        initial_torque: Sequence[float] | None = None,
        payload: Payload | None = None,
        locked_joints: Mapping[str, float] | None = None,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        timestep: float = DEFAULT_TIMESTEP,
        probe_radius: float = DEFAULT_PROBE_RADIUS,
        solref: Sequence[float] = DEFAULT_SOLREF,
        solreffriction: Sequence[float] = DEFAULT_SOLREFFRICTION,
        solimp: Sequence[float] = DEFAULT_SOLIMP,
        cone: str = "elliptic",
        condim: int = 3,
        noslip_iterations: int = 0,
        integrator: str = "Euler",
        max_lost_contact_steps: int = DEFAULT_MAX_LOST_CONTACT_STEPS,
    ):
        if not sample_time > 0.0 or not timestep > 0.0:
            raise ValueError(f"sample_time and timestep must be positive, got {sample_time} and {timestep}")
        steps = round(sample_time / timestep)
        if steps < 1 or abs(steps * timestep - sample_time) > 1e-9 * sample_time:
            raise ValueError(
                f"sample_time {sample_time} s must be an integer multiple of the physics timestep {timestep} s"
            )
        if not friction >= 0.0:
            raise ValueError(f"friction must be >= 0, got {friction}")
        if not probe_radius > 0.0:
            raise ValueError(f"probe_radius must be positive, got {probe_radius}")
        if cone not in _CONES:
            raise ValueError(f"cone must be one of {sorted(_CONES)}, got {cone!r}")
        if integrator not in _INTEGRATORS:
            raise ValueError(f"integrator must be one of {sorted(_INTEGRATORS)}, got {integrator!r}")
        if condim not in (1, 3):
            raise ValueError(f"condim must be 1 (frictionless) or 3 (Coulomb friction), got {condim}")
        if max_lost_contact_steps < 0:
            raise ValueError(f"max_lost_contact_steps must be >= 0, got {max_lost_contact_steps}")
        self.sample_time = float(sample_time)
        self.timestep = float(timestep)
        self.steps_per_sample = steps
        self.friction = float(friction)
        self.plane_point = np.asarray(plane_point, dtype=float)
        self.plane_normal = _unit(plane_normal, "plane_normal")
        self.probe_radius = float(probe_radius)
        self.max_lost_contact_steps = int(max_lost_contact_steps)

        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(description))
        locked_joints = dict(locked_joints or {})
        _drop_mimic_constraints(spec, set(locked_joints))
        for name, value in locked_joints.items():
            _lock_joint(spec, name, float(value))
        tool_body = spec.body(tool_frame)
        if tool_body is None:
            raise ValueError(f"tool frame {tool_frame!r} is not a link of the URDF")
        self.tool_frame = tool_frame
        self._configure(spec, gravity, cone, integrator, noslip_iterations)
        joints = list(spec.joints)
        if len(joints) != JOINT_COUNT:
            raise ValueError(
                f"MujocoPlant serves arms with {JOINT_COUNT} joints (x = [p; theta]); this URDF has "
                f"{len(joints)} movable joints ({[joint.name for joint in joints]}): lock the extra ones"
            )
        for joint in joints:
            if joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                raise ValueError(f"joint {joint.name!r} is neither revolute nor prismatic")
            self._configure_joint(spec, joint)
        if payload is not None:
            self._add_payload(spec, payload)
        tool_body.add_geom(
            name=_PROBE_NAME,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[self.probe_radius, 0.0, 0.0],
            mass=0.0,
            contype=0,
            conaffinity=0,
        )
        spec.worldbody.add_geom(
            name=_PLANE_NAME,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 1.0],
            pos=self.plane_point - self.probe_radius * self.plane_normal,
            quat=_quat_z_to(self.plane_normal),
            contype=0,
            conaffinity=0,
        )
        # the only contact there can be: an explicit pair, so that friction gets its own solref
        contact = spec.add_pair(geomname1=_PROBE_NAME, geomname2=_PLANE_NAME, condim=condim)
        contact.friction = [self.friction, self.friction, 0.0, 0.0, 0.0]
        contact.solref = list(solref)
        contact.solreffriction = list(solreffriction)
        contact.solimp = list(solimp)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.joint_names = [self.model.joint(index).name for index in range(self.model.njnt)]
        self._probe = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, _PROBE_NAME)
        self._plane = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, _PLANE_NAME)
        self.tool_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, tool_frame)

        self.data.qpos[:] = self._vector(position, "position")
        self.data.qvel[:] = self._vector(velocity, "velocity")
        self.torque = (
            np.zeros(JOINT_COUNT) if initial_torque is None else self._vector(initial_torque, "initial_torque")
        )
        self.data.ctrl[:] = self.torque
        self.time = 0.0
        self.samples = 0
        #: sliding reversals are events of the rigid plant only; a soft contact has none to report
        self.reversals: list[float] = []
        #: mean probe force over the last sample's physics steps (None before the first step)
        self._mean_force: np.ndarray | None = None
        self.lost_contact_steps = 0  # consecutive physics steps without contact, now
        self.steps_without_contact = 0  # physics steps without contact, in all
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ model building
    def _configure(
        self, spec: mujoco.MjSpec, gravity: Sequence[float], cone: str, integrator: str, noslip: int
    ) -> None:
        option = spec.option
        option.timestep = self.timestep
        option.gravity = np.asarray(gravity, dtype=float)
        option.cone = _CONES[cone]
        option.integrator = _INTEGRATORS[integrator]
        option.noslip_iterations = int(noslip)

    @staticmethod
    def _configure_joint(spec: mujoco.MjSpec, joint: mujoco.MjsJoint) -> None:
        """No limits, damping, armature, friction or springs (neither the rigid plant nor the model has them)."""
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.damping = np.zeros_like(np.asarray(joint.damping, dtype=float))
        joint.armature = 0.0
        joint.frictionloss = 0.0
        joint.stiffness = np.zeros_like(np.asarray(joint.stiffness, dtype=float))
        motor = spec.add_actuator(name=f"{joint.name}_motor", target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
        motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE

    @staticmethod
    def _add_payload(spec: mujoco.MjSpec, payload: Payload) -> None:
        link = spec.body(payload.link)
        if link is None:
            raise ValueError(f"payload link {payload.link!r} is not a link of the URDF")
        ixx, ixy, ixz, iyy, iyz, izz = payload.inertia
        link.add_body(
            name=_PAYLOAD_NAME,
            mass=payload.mass,
            ipos=list(payload.center_of_mass),
            fullinertia=[ixx, iyy, izz, ixy, ixz, iyz],
            explicitinertial=True,
        )

    @staticmethod
    def _vector(values: Sequence[float], name: str) -> np.ndarray:
        array = np.asarray(values, dtype=float).copy()
        if array.shape != (JOINT_COUNT,) or not np.all(np.isfinite(array)):
            raise ValueError(f"{name} must hold {JOINT_COUNT} finite numbers, got {values!r}")
        return array

    # ----------------------------------------------------------------- public interface
    @property
    def q(self) -> np.ndarray:
        """Joint positions (rad or m)."""
        return self.data.qpos.copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities."""
        return self.data.qvel.copy()

    def measure(self) -> PlantMeasurement:
        """Sensor readings at the current sample, under the torque still being held.

        The contact force is the mean over the physics steps of the sample just ended (at
        t = 0 the present one): a soft contact's force varies from step to step as the probe
        settles and slides, and a sensor read once per sample averages it (its anti-aliasing
        filter), rather than picking one step's value.
        """
        if self._mean_force is None:
            mujoco.mj_forward(self.model, self.data)
            force = self.probe_force()
        else:
            force = self._mean_force
        contact_force = np.concatenate([force, np.zeros(3)])
        normal_force = np.array([float(self.plane_normal @ force)])
        return PlantMeasurement(self.time, self.q, self.qd, contact_force, normal_force, self.torque.copy())

    def step(self, torque: Sequence[float], samples: int = 1) -> None:
        """Hold ``torque`` for ``samples`` sample times (in physics steps) and advance."""
        if samples < 1:
            raise ValueError(f"samples must be at least 1, got {samples}")
        self.torque = self._vector(torque, "torque")
        self.data.ctrl[:] = self.torque
        data, model = self.data, self.model
        warnings = int(data.warning.number[_STATE_WARNINGS].sum())
        start = self.samples * self.sample_time
        force_sum = np.zeros(3)
        for index in range(samples * self.steps_per_sample):
            mujoco.mj_step(model, data)
            force_sum += self.probe_force()
            # the probe-plane pair is the only contact there can be (every geom has contype = conaffinity = 0)
            if data.ncon:
                self.lost_contact_steps = 0
            else:
                self._count_lost_contact(start + (index + 1) * self.timestep)
        # MuJoCo checks qpos, qvel and qacc itself (mj_checkPos/Vel/Acc): it counts a warning and resets the state
        diverged = int(data.warning.number[_STATE_WARNINGS].sum()) != warnings
        if diverged or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            self._raise_fault(start + samples * self.sample_time)
        self._mean_force = force_sum / (samples * self.steps_per_sample)
        self.samples += samples
        self.time = self.samples * self.sample_time

    def probe_force(self) -> np.ndarray:
        """Force (world frame) the probe exerts on the plane, summed over the contacts MuJoCo found last."""
        total = np.zeros(3)
        wrench = np.zeros(6)
        contacts = self.data.contact
        geoms, frames = contacts.geom, contacts.frame
        for index in range(self.data.ncon):
            first, second = int(geoms[index, 0]), int(geoms[index, 1])
            if {first, second} != {self._probe, self._plane}:
                continue
            mujoco.mj_contactForce(self.model, self.data, index, wrench)
            # the contact frame's rows are its axes (normal first, from geom[0] to geom[1]);
            # the force is the one geom[0] exerts on geom[1]
            on_second = frames[index].reshape(3, 3).T @ wrench[:3]
            total += on_second if second == self._plane else -on_second
        return total

    def penetration(self) -> float:
        """How far the tool point is below the plane (m); negative above it."""
        tool_point = self.data.xpos[self.tool_body]
        return float(-self.plane_normal @ (tool_point - self.plane_point))

    # ------------------------------------------------------------------------ checks
    def _raise_fault(self, time: float) -> None:
        bad = [mujoco.mjtWarning(kind).name for kind in _STATE_WARNINGS if self.data.warning.number[kind]]
        raise PlantFaultError(
            time,
            f"MuJoCo found a non-finite or diverging state ({', '.join(bad) or 'NaN state'}) and reset it; "
            f"torque held {np.round(self.torque, 6).tolist()} N m",
        )

    def _count_lost_contact(self, time: float) -> None:
        self.lost_contact_steps += 1
        self.steps_without_contact += 1
        if self.lost_contact_steps > self.max_lost_contact_steps:
            raise ContactLostError(
                time,
                f"the probe has been off the plane for {self.lost_contact_steps} consecutive physics steps "
                f"({self.lost_contact_steps * self.timestep * 1e3:.1f} ms; at most {self.max_lost_contact_steps} "
                "allowed)",
            )
