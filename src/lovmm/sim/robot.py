"""A suction-gripper arm on a mobile base, and its pick and place primitives.

The robot is a URDF this module writes (to a per-user cache directory): a wheeled base with
a mast, and on the mast a Cartesian arm (prismatic x, y, z) ending in a yaw-pitch-roll wrist
that carries the suction cup, so the tool reaches any SE(3) pose inside the joint limits.
The tool frame is the suction tip; at zero wrist angles it points straight down, so a pose
with identity rotation means "suction pointing down, tool yaw 0".

Motion is kinematic (joints are set, not simulated), because nothing in these tasks depends
on arm dynamics; physics runs only where it matters: a short hold test after the lift (does the
object follow the suction?) and settling after release. ``pick`` and ``place`` are the two
primitives (a held object is carried kinematically in between, also while the base moves);
``pick_and_place`` is one after the other.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.core.atomic import atomic_write_bytes
from lovmm.sim import poses
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World

MAST_HEIGHT = 1.6
REACH_XY = 2.0
Z_RANGE = (-1.6, 0.3)
WRIST_TILT_LIMIT = 1.2  # rad, for pitch and roll
_JOINTS = ("arm_x", "arm_y", "arm_z", "wrist_yaw", "wrist_pitch", "wrist_roll")

ROBOT_URDF = """<?xml version="1.0"?>
<robot name="lovmm_mobile_suction">
  <material name="base"><color rgba="0.25 0.27 0.32 1"/></material>
  <material name="metal"><color rgba="0.7 0.72 0.75 1"/></material>
  <material name="wheel"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="cup"><color rgba="0.15 0.35 0.8 1"/></material>
  <link name="base_link">
    <inertial><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <visual><origin xyz="0 0 0.16"/><geometry><box size="0.55 0.45 0.2"/></geometry><material name="base"/></visual>
    <visual><origin xyz="0.2 0.24 0.08" rpy="1.5708 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry><material name="wheel"/></visual>
    <visual><origin xyz="0.2 -0.24 0.08" rpy="1.5708 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry><material name="wheel"/></visual>
    <visual><origin xyz="-0.2 0.24 0.08" rpy="1.5708 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry><material name="wheel"/></visual>
    <visual><origin xyz="-0.2 -0.24 0.08" rpy="1.5708 0 0"/><geometry><cylinder radius="0.08" length="0.05"/></geometry><material name="wheel"/></visual>
    <visual><origin xyz="0 0 {mast_mid}"/><geometry><box size="0.08 0.08 {mast_len}"/></geometry><material name="metal"/></visual>
    <visual><origin xyz="0.06 0 {mast_top}"/><geometry><box size="0.1 0.06 0.05"/></geometry><material name="base"/></visual>
  </link>
  <link name="x_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><box size="0.06 0.06 0.04"/></geometry><material name="metal"/></visual>
  </link>
  <link name="y_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><box size="0.05 0.05 0.04"/></geometry><material name="metal"/></visual>
  </link>
  <link name="z_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><box size="0.03 0.03 0.3"/></geometry><material name="metal"/></visual>
  </link>
  <link name="yaw_link">
    <inertial><mass value="0.05"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="pitch_link">
    <inertial><mass value="0.05"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="suction_link">
    <inertial><mass value="0.05"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.012" length="0.06"/></geometry><material name="cup"/></visual>
  </link>
  <joint name="arm_x" type="prismatic"><parent link="base_link"/><child link="x_link"/>
    <origin xyz="0 0 {mast_top}"/><axis xyz="1 0 0"/><limit lower="-{reach}" upper="{reach}" effort="1000" velocity="2"/></joint>
  <joint name="arm_y" type="prismatic"><parent link="x_link"/><child link="y_link"/>
    <axis xyz="0 1 0"/><limit lower="-{reach}" upper="{reach}" effort="1000" velocity="2"/></joint>
  <joint name="arm_z" type="prismatic"><parent link="y_link"/><child link="z_link"/>
    <axis xyz="0 0 1"/><limit lower="{zlo}" upper="{zhi}" effort="1000" velocity="2"/></joint>
  <joint name="wrist_yaw" type="revolute"><parent link="z_link"/><child link="yaw_link"/>
    <axis xyz="0 0 1"/><limit lower="-3.1416" upper="3.1416" effort="100" velocity="6"/></joint>
  <joint name="wrist_pitch" type="revolute"><parent link="yaw_link"/><child link="pitch_link"/>
    <axis xyz="0 1 0"/><limit lower="-{tilt}" upper="{tilt}" effort="100" velocity="6"/></joint>
  <joint name="wrist_roll" type="revolute"><parent link="pitch_link"/><child link="suction_link"/>
    <axis xyz="1 0 0"/><limit lower="-{tilt}" upper="{tilt}" effort="100" velocity="6"/></joint>
</robot>
"""


def robot_urdf_path() -> str:
    """Write the robot URDF to the cache directory (once, atomically) and return its path."""
    text = ROBOT_URDF.format(
        mast_mid=MAST_HEIGHT / 2 + 0.13, mast_len=MAST_HEIGHT - 0.26, mast_top=MAST_HEIGHT, reach=REACH_XY,
        zlo=Z_RANGE[0], zhi=Z_RANGE[1], tilt=WRIST_TILT_LIMIT,
    )
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    root = Path(os.environ.get("LOVMM_CACHE", Path(tempfile.gettempdir()) / f"lovmm-cache-{os.getuid()}"))
    path = root / "urdf" / f"mobile_suction_{digest}.urdf"
    if not path.is_file():
        atomic_write_bytes(path, text.encode())
    return str(path)


def suction_contact(world: World, ws: Workspace, pick_pose: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    """Where a suction descending along ``pick_pose``'s tool axis first touches something.

    Returns the approach start (world), the body touched (-1: nothing) and the contact point
    (world). The ray starts above the workspace box, so the given height only sets the axis.
    """
    pick_w = ws.to_world(pick_pose)
    down = poses.rotate(pick_w[3:], np.array([0.0, 0.0, -1.0]))
    start = pick_w[:3] - down * (ws.bounds[2, 1] - pick_pose[2] + 0.05) / max(-float(down[2]), 0.2)
    end = start + down * (ws.bounds[2, 1] - ws.bounds[2, 0] + 0.3) / max(-float(down[2]), 0.2)
    hit = p.rayTest(start.tolist(), end.tolist(), physicsClientId=world.cid)[0]
    return start, int(hit[0]), np.array(hit[3], dtype=np.float64)


@dataclass
class PrimitiveResult:
    """What a pick, place or pick-and-place did: ``ok`` False with a ``reason`` on failure."""

    ok: bool
    reason: str
    body: int | None = None  # the object that was (or is being) carried


class MobileSuctionRobot:
    """The mobile suction robot: base pose, kinematic arm, suction, and the pick and place primitives."""

    def __init__(self, world: World, base_pose: np.ndarray) -> None:
        self.world = world
        self.cid = world.cid
        self.body = p.loadURDF(robot_urdf_path(), base_pose[:3].tolist(), base_pose[3:].tolist(), useFixedBase=True,
                               physicsClientId=self.cid)
        self.joint_ids = list(range(p.getNumJoints(self.body, physicsClientId=self.cid)))
        names = [p.getJointInfo(self.body, j, physicsClientId=self.cid)[1].decode() for j in self.joint_ids]
        if tuple(names) != _JOINTS:
            raise RuntimeError(f"robot URDF joints {names} differ from {_JOINTS}")
        self.tip_link = self.joint_ids[-1]
        for link in [-1, *self.joint_ids]:  # the arm is kinematic: it must not push the scene
            p.setCollisionFilterGroupMask(self.body, link, 0, 0, physicsClientId=self.cid)
        for j in self.joint_ids:
            p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, force=0, physicsClientId=self.cid)
        self.base_pose = poses.check_pose(base_pose, "robot base pose")
        self.held: int | None = None
        self.last_lifted: int | None = None  # the body the last pick attached (the evaluator's record; None: none)
        self._constraint: int | None = None
        self._held_rel: np.ndarray | None = None
        self.home()

    # -- base and arm ---------------------------------------------------------------
    def move_base(self, base_pose: np.ndarray) -> None:
        """Teleport the mobile base (navigation is someone else's job; this is its result).

        The arm parks; a held object rides along under the parked tool.
        """
        self.base_pose = poses.check_pose(base_pose, "robot base pose")
        p.resetBasePositionAndOrientation(self.body, self.base_pose[:3].tolist(), self.base_pose[3:].tolist(),
                                          physicsClientId=self.cid)
        self.home()

    def joint_values(self, tool_pose_world: np.ndarray) -> np.ndarray | None:
        """Joint values that put the suction tip at a world pose, or None when out of reach."""
        local = poses.multiply(poses.invert(self.base_pose), tool_pose_world)
        x, y, z = local[0], local[1], local[2] - MAST_HEIGHT
        roll, pitch, yaw = geometry.euler_from_quat(local[3:])
        ok = (abs(x) <= REACH_XY and abs(y) <= REACH_XY and Z_RANGE[0] <= z <= Z_RANGE[1]
              and abs(pitch) <= WRIST_TILT_LIMIT and abs(roll) <= WRIST_TILT_LIMIT)
        return np.array([x, y, z, yaw, pitch, roll]) if ok else None

    def set_joints(self, q: np.ndarray) -> None:
        """Set all arm joints at once (kinematic)."""
        for j, v in zip(self.joint_ids, q):
            p.resetJointState(self.body, j, float(v), 0.0, physicsClientId=self.cid)

    def home(self) -> None:
        """Park the tool above the base, outside every workspace image (a held object comes along)."""
        self.set_joints(np.zeros(6))
        if self.held is not None:
            self.world.set_pose(self.held, poses.multiply(self.tool_pose(), self._held_rel))

    def tool_pose(self) -> np.ndarray:
        """World pose of the suction tip."""
        st = p.getLinkState(self.body, self.tip_link, computeForwardKinematics=True, physicsClientId=self.cid)
        return poses.make_pose(st[4], st[5])

    def _move(self, tool_pose_world: np.ndarray) -> bool:
        q = self.joint_values(tool_pose_world)
        if q is None:
            return False
        self.set_joints(q)
        if self.held is not None and self._held_rel is not None:
            self.world.set_pose(self.held, poses.multiply(tool_pose_world, self._held_rel))
        return True

    # -- suction --------------------------------------------------------------------
    def attach(self, body: int, tool_pose_world: np.ndarray) -> None:
        """Suction on: a fixed constraint from the tip to ``body`` at their current relative pose."""
        rel = poses.multiply(poses.invert(tool_pose_world), self.world.pose(body))
        inv = poses.invert(rel)
        self._constraint = p.createConstraint(
            self.body, self.tip_link, body, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], inv[:3].tolist(),
            childFrameOrientation=inv[3:].tolist(), physicsClientId=self.cid,
        )
        p.changeConstraint(self._constraint, maxForce=200, physicsClientId=self.cid)
        self.held, self._held_rel = body, rel

    def release(self) -> None:
        """Suction off."""
        if self._constraint is not None:
            p.removeConstraint(self._constraint, physicsClientId=self.cid)
        self._constraint, self.held, self._held_rel = None, None, None

    # -- the primitives ---------------------------------------------------------------
    # Both environments step through these: ``TabletopEnv.step`` is ``pick_and_place``; the
    # household env picks, drives with the object held under the parked tool, and places.
    #
    # A picked object is held relative to the suction *contact* (where the descending cup first
    # touched it), not relative to the commanded pick pose: the cup stops there, so that is where
    # a real suction holds the object, whatever height the caller's pose said. The oracle picks
    # at that same contact (``Task.oracle`` casts the ray of ``suction_contact``), so its place
    # poses, and the demonstrations made of them, say where the contact point goes; a model's
    # pick read off a heightmap is held the way the cup actually touched the object. (Holding
    # relative to the commanded pose made a hollow object land centimetres too low whenever that
    # pose lay below the collision hull the cup stopped on.)

    def pick(self, ws: Workspace, pick_pose: np.ndarray, graspable: set[int], approach: float = 0.1) -> PrimitiveResult:
        """Suction the object under ``pick_pose`` (frame of ``ws``) and lift it; ``held`` is then that body.

        Approach from above along the tool axis, descend until contact, suction the touched body
        (only bodies in ``graspable``), lift, and run a short hold test with physics (an object
        that does not follow the cup is dropped). A pose that is not 7 finite numbers raises
        ``ValueError`` (it is the caller's bug, not a bad move); every other failure is a result.
        """
        pick_pose = poses.check_pose(pick_pose, "pick pose")
        if self.held is not None:
            return PrimitiveResult(False, "already holding an object; place it first", self.held)
        self.last_lifted = None
        if not ws.contains_xy(pick_pose[:3]):
            return PrimitiveResult(False, _outside("pick", pick_pose, ws))
        pick_w = ws.to_world(pick_pose)
        start, body, hit_pos = suction_contact(self.world, ws, pick_pose)
        if self.joint_values(poses.make_pose(start, pick_w[3:])) is None:
            return PrimitiveResult(False, "pick pose is out of the arm's reach")
        if body < 0 or body not in graspable:
            what = "nothing" if body < 0 else self.world.objects[body].name if body in self.world.objects else "a fixed surface"
            self.home()
            return PrimitiveResult(False, f"nothing attached: the suction touched {what}")
        contact = poses.make_pose(hit_pos, pick_w[3:])
        if not self._move(contact):
            self.home()
            return PrimitiveResult(False, "pick contact is out of the arm's reach")
        self.attach(body, contact)
        self.last_lifted = body
        lift = poses.make_pose(contact[:3] + np.array([0, 0, approach + 0.1]), contact[3:])
        if not self._move(lift):
            self.drop()
            return PrimitiveResult(False, "lift is out of the arm's reach", body)
        # Hold test: a few physics steps with the arm still; an object that does not follow is dropped.
        expected = self.world.pose(body)
        for _ in range(3):
            self.set_joints(self.joint_values(lift))
            self.world.step(1)
        if np.linalg.norm(self.world.pose(body)[:3] - expected[:3]) > 0.02:
            self.drop()
            return PrimitiveResult(False, "object dropped during the lift", body)
        self.world.set_pose(body, expected)
        return PrimitiveResult(True, "holding", body)

    def place(self, ws: Workspace, place_pose: np.ndarray, approach: float = 0.1) -> PrimitiveResult:
        """Put the held object down at ``place_pose`` (frame of ``ws``, an SE(3) tool pose) and release it.

        Approach from above along the place pose's tool axis, release, park the arm and let
        physics settle. When the pose is outside ``ws`` or out of reach the object is dropped
        where it hangs. A pose that is not 7 finite numbers raises ``ValueError``.
        """
        place_pose = poses.check_pose(place_pose, "place pose")
        if self.held is None:
            return PrimitiveResult(False, "not holding anything; pick first")
        body = self.held
        if not ws.contains_xy(place_pose[:3]):
            self.drop()
            return PrimitiveResult(False, _outside("place", place_pose, ws) + "; the object was dropped", body)
        place_w = ws.to_world(place_pose)
        up = poses.rotate(place_w[3:], np.array([0.0, 0.0, 1.0]))
        pre_place = poses.make_pose(place_w[:3] + up * approach, place_w[3:])
        if not self._move(pre_place) or not self._move(place_w):
            self.drop()
            return PrimitiveResult(False, "place pose is out of the arm's reach; the object was dropped", body)
        self.release()
        self.home()
        self.world.settle()
        return PrimitiveResult(True, "placed", body)

    def drop(self) -> None:
        """Suction off where the object hangs, park the arm and let it fall and settle."""
        self.release()
        self.home()
        self.world.settle()

    def pick_and_place(
        self, pick_ws: Workspace, pick_pose: np.ndarray, place_ws: Workspace, place_pose: np.ndarray,
        graspable: set[int], approach: float = 0.1,
    ) -> PrimitiveResult:
        """``pick`` at ``pick_pose`` (pick-workspace frame), then ``place`` at ``place_pose`` (place-workspace frame).

        Both poses are checked first, so a place outside its workspace moves nothing.
        """
        pick_pose = poses.check_pose(pick_pose, "pick pose")
        place_pose = poses.check_pose(place_pose, "place pose")
        if not place_ws.contains_xy(place_pose[:3]) and pick_ws.contains_xy(pick_pose[:3]):
            return PrimitiveResult(False, _outside("place", place_pose, place_ws))
        res = self.pick(pick_ws, pick_pose, graspable, approach)
        return self.place(place_ws, place_pose, approach) if res.ok else res


def _outside(what: str, pose: np.ndarray, ws: Workspace) -> str:
    return f"{what} position {np.round(pose[:3], 3).tolist()} is outside the {ws.name} workspace"
