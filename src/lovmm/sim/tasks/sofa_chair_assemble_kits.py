"""Task-D sofa-chair-assemble-kits: put shaped pieces from the sofa into the matching holes of
the kit board on the chair, one instruction per piece.

TSR (count-based): pieces matching their hole's pose (within 1 cm and 15 deg, modulo the
shape's symmetry) over the number of pieces.
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject

PIECE = 0.08
THICK = 0.02


@TASKS.register("sofa-chair-assemble-kits")
class SofaChairAssembleKits(Task):
    """Put the {color} {shape} to the {shape} hole (sofa -> chair)."""

    pick_surface = "sofa"
    place_surface = "chair"
    shapes = objects.SEEN_SHAPES
    unseen_shapes = objects.UNSEEN_SHAPES
    colors = objects.SEEN_COLORS
    unseen_colors = objects.UNSEEN_COLORS

    def build(self, rng: np.random.Generator) -> None:
        shapes = list(objects.pick_split(self.split, self.shapes, self.unseen_shapes, self.unseen))
        colors = [c for c in objects.pick_split(self.split, self.colors, self.unseen_colors, self.unseen) if c != "brown"]
        n = int(rng.integers(3, 6))
        chosen = [str(s) for s in rng.choice(shapes, size=min(n, len(shapes)), replace=False)]
        n = len(chosen)
        board = np.array([0.11 * n + 0.02, 0.11, 0.02])  # long along the workspace x (rows)
        board_yaw = float(rng.uniform(-0.15, 0.15)) + (math.pi if rng.random() < 0.5 else 0.0)
        ext = np.abs(poses.geometry.quat_to_matrix(poses.yaw_quat(board_yaw))[:2, :2]) @ board[:2] / 2
        b = self.place_ws.bounds
        bx = float(rng.uniform(b[0, 0] + ext[0] + 0.02, b[0, 1] - ext[0] - 0.02))
        by = float(rng.uniform(b[1, 0] + ext[1] + 0.02, b[1, 1] - ext[1] - 0.02))
        board_pose = self.place_on(self.place_ws, bx, by, board[2], board_yaw)
        xs = (np.arange(n) - (n - 1) / 2) * 0.11
        holes = [(s, np.array([x, 0.0]), float(rng.uniform(0, 2 * math.pi))) for s, x in zip(chosen, xs)]
        self.board, self.holes = objects.kit_board(self.world, board_pose, board, holes, hole_size=PIECE)
        self.hole_targets = [poses.multiply(board_pose, poses.make_pose([h[1][0], h[1][1], THICK / 2 + 0.001], poses.yaw_quat(h[2])))
                             for h in holes]
        self.targets: list[SimObject] = []
        for s in chosen:
            x, y = self.free_spot(rng, self.pick_ws, PIECE * 0.6)
            pose = self.place_on(self.pick_ws, x, y, THICK / 2 + 0.001, float(rng.uniform(0, 2 * math.pi)))
            self.targets.append(objects.shape_object(self.world, pose, s, str(rng.choice(colors)), PIECE, THICK))
        self.n_targets = n

    def _next(self) -> int | None:
        for i, (obj, target) in enumerate(zip(self.targets, self.hole_targets)):
            if not self.pose_match(obj, target):
                return i
        return None

    @property
    def lang(self) -> str:
        i = self._next()
        obj = self.targets[i if i is not None else -1]
        return f"put the {obj.color} {obj.shape} to the {obj.shape} hole"

    def plan(self) -> tuple[int, np.ndarray] | None:
        i = self._next()
        if i is None:
            return None
        obj, target = self.targets[i], self.hole_targets[i]
        # Of the symmetric equivalents of the hole pose, turn the piece the least.
        cur_yaw = float(poses.geometry.euler_from_quat(self.world.pose(obj.body)[3:])[2])
        tgt_yaw = float(poses.geometry.euler_from_quat(target[3:])[2])
        if obj.symmetry > 0:
            k = round((cur_yaw - tgt_yaw) / obj.symmetry)
            tgt_yaw += k * obj.symmetry
        else:
            tgt_yaw = cur_yaw
        return obj.body, poses.make_pose(target[:3], poses.yaw_quat(tgt_yaw))

    def tsr(self) -> float:
        return sum(self.pose_match(o, t) for o, t in zip(self.targets, self.hole_targets)) / len(self.targets)
