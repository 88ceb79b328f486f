"""Small-displacement pairs from the collected observations (compact CNN training).

The collected pairs (o_i, o_b) never come closer than about a centimetre to b (Algorithm 1 samples
poses around it), while Algorithm 2 stops at 5 mm, so the precision that decides success is the
one least trained. Every observation's pose relative to b follows from its label, so two
observations i, k of one demonstration give a labelled pair (o_i, o_k) with d = d^E(p_i -> p_k).
Taking as goal an observation near b and as live one of its nearest neighbours (itself included)
gives pairs from 0 to a few centimetres, in views like those near the bottleneck.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rarbot.align.dataset import AlignDemo
from rarbot.align.frames import poses_from_labels, wrap_angle
from rarbot.align.symmetry import symmetric_relative_labels


@dataclass
class GoalSwapSampler:
    poses: list[np.ndarray]  # per demo, [I,4] in the frame of b
    symmetry: list[tuple[int, np.ndarray | None]]  # per demo, (order, object axis in b's frame)
    goals: list[np.ndarray]  # per demo, indices of (training) observations near b
    neighbours: list[np.ndarray]  # per demo, [len(goals), K] nearest training observations

    @staticmethod
    def build(
        demos: list[AlignDemo], train_rows: np.ndarray, radius_m: float, k: int
    ) -> GoalSwapSampler:
        """Only training observations (train_rows) are used as goals or neighbours."""
        poses, goals, neighbours = [], [], []
        symmetry = [(d.symmetry, d.axis_in_b) for d in demos]
        for i, d in enumerate(demos):
            p = poses_from_labels(d.labels)
            poses.append(p)
            rows = train_rows[train_rows[:, 0] == i, 1]
            if len(rows) == 0:
                goals.append(np.zeros(0, np.int64))
                neighbours.append(np.zeros((0, 1), np.int64))
                continue
            near = rows[np.linalg.norm(d.labels[rows, :3], axis=1) < radius_m]
            # pose distance: metres plus the angle at a 5 cm lever arm
            diff = p[near][:, None, :] - p[rows][None, :, :]
            dist = np.linalg.norm(diff[..., :3], axis=2) + 0.05 * np.abs(wrap_angle(diff[..., 3]))
            kk = min(k, len(rows))
            nn = rows[np.argsort(dist, axis=1)[:, :kk]] if len(near) else np.zeros((0, kk), int)
            goals.append(near)
            neighbours.append(nn)
        return GoalSwapSampler(poses, symmetry, goals, neighbours)

    def sample(
        self, demo_idx: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For each demo index: (demo, live obs, goal obs, label d^E(live -> goal)); rows whose
        demo has no goal candidate are dropped."""
        out_d, out_l, out_g = [], [], []
        for i in demo_idx:
            g = self.goals[i]
            if len(g) == 0:
                continue
            a = int(rng.integers(len(g)))
            out_d.append(i)
            out_g.append(int(g[a]))
            out_l.append(int(self.neighbours[i][a][rng.integers(self.neighbours[i].shape[1])]))
        d, li, gi = (np.asarray(v, np.int64) for v in (out_d, out_l, out_g))
        if len(d) == 0:
            return d, li, gi, np.zeros((0, 4))
        p = np.stack([self.poses[i][j] for i, j in zip(d, li, strict=True)])
        q = np.stack([self.poses[i][j] for i, j in zip(d, gi, strict=True)])
        # towards the goal's equivalent nearest in yaw, as the collected pairs' targets are
        lab = np.empty((len(d), 4))
        for k, i in enumerate(d):
            order, axis = self.symmetry[i]
            lab[k] = symmetric_relative_labels(p[k : k + 1], q[k : k + 1], axis, order)[0]
        return d, li, gi, lab
