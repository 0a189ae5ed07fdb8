"""A robot arm read from any URDF: the serial chain base -> tool, its limits and its link geometry.

A robot is data: a URDF (with meshes or primitive geometry), the two links that bound the arm
chain (``base_link`` and the tool frame), and what the scene adds (base pose, gripper). Everything
that needs the arm -- the batched IK, the reach bound, collision bodies, the playback -- reads a
:class:`RobotModel`; the shipped UR3e (:mod:`kinematics.model.ur3e`) is one, loaded the same way
from ``kinematics/data/ur3e.urdf``.

What is read from the URDF:

* the joints on the path ``base_link -> tool_link`` (fixed, revolute, continuous, prismatic), with
  their origins, axes and ``<limit lower upper velocity effort>``; a continuous joint gets
  ``+-2 pi`` (a revolute joint without limits is rejected: the URDF spec requires them);
* acceleration limits where the description gives them (``<limit acceleration=...>`` is not in the
  URDF spec, but some descriptions carry it); ``None`` otherwise;
* per link its ``<visual>`` and ``<collision>`` elements: box, cylinder, sphere, mesh (filename
  resolved: ``package://pkg/rel`` against the given package folders or the URDF's ancestors,
  relative paths against the URDF's folder);
* the link adjacency (parent and child of every joint of the whole tree), the default set of
  link pairs exempt from self-collision checks.

The loader is :mod:`kinematics.model.urdf_loader`; its errors are :class:`UrdfError` (a
``ValueError``) naming the file and the element.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from kinematics.model import transforms as tf


class UrdfError(ValueError):
    """An unusable robot description; the message names the file and the element."""


@dataclass(frozen=True)
class Primitive:
    """One primitive of a link, in the link frame.

    ``shape`` is ``"cylinder"`` (``size = (radius, length)``, axis = local z, centred), ``"box"``
    (``size = (x, y, z)`` edge lengths, centred) or ``"sphere"`` (``size = (radius,)``);
    ``origin`` is the ``[4, 4]`` link -> primitive pose.
    """

    shape: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def origin(self) -> np.ndarray:
        return tf.pose(self.xyz, self.rpy)


@dataclass(frozen=True)
class Mesh:
    """A mesh of a link: ``path`` (resolved, absolute), ``scale[3]``, pose in the link frame."""

    path: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shape: str = "mesh"

    @property
    def origin(self) -> np.ndarray:
        return tf.pose(self.xyz, self.rpy)


@dataclass(frozen=True)
class Joint:
    """One joint of the chain: ``origin`` parent link -> joint frame (at zero joint value).

    ``limit`` is ``(lower, upper)`` for a moving joint, ``None`` for a fixed one; a revolute joint
    turns about ``axis`` (unit, joint frame), a prismatic one slides along it. ``velocity`` and
    ``acceleration`` are the URDF's limits (rad/s, rad/s^2 or m/s, m/s^2), ``None`` where not given.
    """

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    limit: tuple[float, float] | None  # None: fixed joint
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    prismatic: bool = False
    velocity: float | None = None
    acceleration: float | None = None

    @property
    def revolute(self) -> bool:
        """A moving joint (the name the chain code has always used; prismatic joints move too)."""
        return self.limit is not None

    @cached_property  # read on every frame of the playback
    def origin(self) -> np.ndarray:
        """``[4, 4]`` parent link -> joint frame (at zero joint angle)."""
        return tf.pose(self.xyz, self.rpy)

    def motion(self, value: float) -> np.ndarray:
        """``[4, 4]`` joint frame -> child link at joint value ``value``."""
        out = np.eye(4)
        axis = np.asarray(self.axis, dtype=np.float64)
        if self.prismatic:
            out[:3, 3] = axis * value
            return out
        if self.axis == (0.0, 0.0, 1.0):  # the common case, written as the chain code always did
            return tf.make_transform(tf.rot_z(value))
        out[:3, :3] = _axis_angle(axis, value)
        return out


def _axis_angle(axis: np.ndarray, angle) -> np.ndarray:
    """Rodrigues: ``[..., 3, 3]`` rotation by ``angle[...]`` about the unit ``axis[3]``."""
    angle = np.asarray(angle, dtype=np.float64)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


@dataclass(frozen=True, eq=False)
class RobotModel:
    """The arm chain ``base_link -> tool_link`` of a URDF, with every link's geometry.

    ``joints``: the chain in order (fixed ones included); ``moving``: the moving joints (the IK's
    ``q`` order); ``visuals`` / ``collisions``: link -> geometry in the link frame (all links of the
    tree); ``adjacent``: frozensets of the two links of every joint of the tree.
    """

    name: str
    source: str  # the URDF path ("" when built from text)
    text: str  # the URDF as read (what pytorch-kinematics parses)
    base_link: str
    tool_link: str
    joints: tuple[Joint, ...]
    visuals: dict[str, tuple]
    collisions: dict[str, tuple]
    adjacent: frozenset = field(default_factory=frozenset)
    # which closed-form solver applies to this chain, if any ("ur3e": kinematics.ik.analytic_ik);
    # set by the loader of a robot whose chain it is known for, never guessed from names
    analytic: str | None = None

    @cached_property
    def moving(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.revolute)

    @property
    def dof(self) -> int:
        return len(self.moving)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.moving)

    @cached_property
    def lower(self) -> np.ndarray:
        return np.array([j.limit[0] for j in self.moving], dtype=np.float64)

    @cached_property
    def upper(self) -> np.ndarray:
        return np.array([j.limit[1] for j in self.moving], dtype=np.float64)

    @cached_property
    def velocity(self) -> np.ndarray | None:
        """``float64[dof]`` velocity limits, or ``None`` unless every moving joint has one."""
        v = [j.velocity for j in self.moving]
        return None if any(x is None for x in v) else np.array(v, dtype=np.float64)

    @cached_property
    def acceleration(self) -> np.ndarray | None:
        a = [j.acceleration for j in self.moving]
        return None if any(x is None for x in a) else np.array(a, dtype=np.float64)

    @cached_property
    def link_names(self) -> tuple[str, ...]:
        """The chain's links, base_link first, tool_link last."""
        return (self.base_link,) + tuple(j.child for j in self.joints)

    @cached_property
    def content_hash(self) -> str:
        return hashlib.sha256(f"{self.base_link}|{self.tool_link}|{self.text}".encode()).hexdigest()

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """``bool[...]``: ``q[..., dof]`` inside the joint limits."""
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)

    def link_frames(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """``q[dof]`` -> ``{link: [4, 4] pose in base_link}`` for every link of the chain."""
        q = np.asarray(q, dtype=np.float64)
        frames = {self.base_link: np.eye(4)}
        current, k = np.eye(4), 0
        for joint in self.joints:
            current = current @ joint.origin
            if joint.revolute:
                current = current @ joint.motion(q[k])
                k += 1
            frames[joint.child] = current
        return frames

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """``tool_link`` in ``base_link``, batched and float64: ``q[..., dof]`` -> ``[..., 4, 4]``."""
        q = np.asarray(q, dtype=np.float64)
        out = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
        k = 0
        for joint in self.joints:
            out = out @ joint.origin
            if joint.revolute:
                m = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4)).copy()
                axis = np.asarray(joint.axis, dtype=np.float64)
                if joint.prismatic:
                    m[..., :3, 3] = q[..., k, None] * axis
                else:
                    m[..., :3, :3] = _axis_angle(axis, q[..., k])
                out = out @ m
                k += 1
        return out

    @cached_property
    def shoulder(self) -> np.ndarray:
        """``[3]`` origin of the first moving joint in base_link: fixed whatever ``q`` is (only fixed
        joints lie before it), the centre of the reach ball and the reference of the grasp spin."""
        current = np.eye(4)
        for joint in self.joints:
            current = current @ joint.origin
            if joint.revolute:
                return current[:3, 3].copy()
        return current[:3, 3].copy()

    @cached_property
    def reach_bound(self) -> float:
        """No configuration puts ``tool_link`` farther than this from :attr:`shoulder`: the sum of
        the joint offsets after the first moving joint (triangle inequality; prismatic joints add
        their largest travel)."""
        total, started = 0.0, False
        for joint in self.joints:
            if started:
                total += float(np.linalg.norm(joint.xyz))
            if joint.revolute:
                if started and joint.prismatic:
                    total += max(abs(joint.limit[0]), abs(joint.limit[1]))
                started = True
        return total

    def serial_chain(self, dtype=None):
        """pytorch-kinematics ``SerialChain`` base_link -> tool_link (float32 unless ``dtype`` is given)."""
        import pytorch_kinematics as pk
        import torch

        chain = pk.build_serial_chain_from_urdf(self.chain_urdf(), self.tool_link, self.base_link)
        return chain.to(dtype=dtype or torch.float32)

    def chain_urdf(self) -> str:
        """A URDF of the chain alone (links without geometry, the joints with origins, axes and
        limits, numbers as ``repr``: they parse back to the same floats). pytorch-kinematics reads
        this rather than the full description: its parser warns on every extension element
        (``<dynamics>``, ``<transmission>``, Gazebo tags) and rejects an encoding declaration."""
        lines = ['<?xml version="1.0"?>', f'<robot name="{_xml_attr(self.name)}">']
        lines += [f'  <link name="{_xml_attr(link)}"/>' for link in self.link_names]
        for j in self.joints:
            kind = "fixed" if j.limit is None else ("prismatic" if j.prismatic else "revolute")
            lines.append(f'  <joint name="{_xml_attr(j.name)}" type="{kind}">')
            lines.append(f'    <parent link="{_xml_attr(j.parent)}"/><child link="{_xml_attr(j.child)}"/>')
            lines.append(f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>')
            if j.limit is not None:
                lines.append(f'    <axis xyz="{_fmt(j.axis)}"/>')
                lines.append(f'    <limit lower="{float(j.limit[0])!r}" upper="{float(j.limit[1])!r}" effort="1" velocity="1"/>')
            lines.append("  </joint>")
        lines.append("</robot>")
        return "\n".join(lines) + "\n"


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _xml_attr(text: str) -> str:
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
