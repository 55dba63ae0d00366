"""Joint values of a hand whose chosen links reach target points: dex-retargeting's position optimiser (nlopt's
SLSQP on pinocchio's kinematics of the hand's URDF, within the joint limits), frame after frame.

The URDF is the one the simulator's model comes from (``KinematicTree.to_urdf``); passive joints follow their
driver through dex-retargeting's mimic-joint adaptor, so only the actuated joints are optimised.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from dex_retargeting.kinematics_adaptor import MimicJointKinematicAdaptor
from dex_retargeting.optimizer import PositionOptimizer
from dex_retargeting.robot_wrapper import RobotWrapper

from advdex_common.description import KinematicTree


@dataclass(frozen=True)
class Settings:
    """The optimiser's loss: a Huber loss over the points' distances (``huber_delta`` m: quadratic below it) plus
    ``norm_delta`` times the squared step from the frame's starting pose (which keeps redundant joints where they
    start). dex-retargeting's defaults are 0.02, 4e-3 and 1e-5 (and no limit on evaluations); these were measured better
    (docs/embodiments.md, "One meaning of JAAS"): its regulariser enters the gradient but not the loss, which
    stalls SLSQP."""

    huber_delta: float = 0.005
    norm_delta: float = 0.0
    ftol_abs: float = 1e-8  # nlopt's stop: the loss changed less than this in a step
    max_evaluations: int = 40  # nlopt's other stop, per frame: an unreachable target is not chased for long


class PointSolver:
    """Solve the actuated joints of ``tree`` for its ``links`` to reach target points in its root frame."""

    def __init__(
        self,
        tree: KinematicTree,
        links: tuple[str, ...],
        joints: tuple[str, ...] | None = None,
        settings: Settings = Settings(),
    ):
        """``joints``: the joints to solve [the actuated ones]; the others stay at 0."""
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / f"{tree.name}.urdf"
            path.write_text(tree.to_urdf())
            self.robot = RobotWrapper(str(path))
        self.links = tuple(links)
        self.joint_names = joints or tuple(j.name for j in tree.actuated_joints)
        self.optimizer = PositionOptimizer(
            self.robot,
            list(self.joint_names),
            list(self.links),
            np.arange(len(self.links)),
            huber_delta=settings.huber_delta,
            norm_delta=settings.norm_delta,
        )
        passive = [j for j in tree.joints if j.coupling is not None and j.coupling.joint in self.joint_names]
        if passive:
            self.optimizer.set_kinematic_adaptor(
                MimicJointKinematicAdaptor(
                    self.robot,
                    list(self.joint_names),
                    source_joint_names=[j.coupling.joint for j in passive],
                    mimic_joint_names=[j.name for j in passive],
                    multipliers=[j.coupling.ratio for j in passive],
                    offsets=[j.coupling.offset for j in passive],
                )
            )
        self.optimizer.opt.set_ftol_abs(settings.ftol_abs)
        self.optimizer.opt.set_maxeval(settings.max_evaluations)
        self.fixed = np.zeros(len(self.optimizer.idx_pin2fixed))
        pinocchio_order = self.optimizer.idx_pin2target
        limits = self.robot.joint_limits[pinocchio_order]
        self.lower, self.upper = limits[:, 0].copy(), limits[:, 1].copy()
        # SLSQP's bounds exactly at the limits (the library widens them by 1e-3 rad by default)
        self.optimizer.set_joint_limit(limits, epsilon=0.0)
        self.link_ids = [self.robot.get_link_index(name) for name in self.links]

    def full_qpos(self, q: np.ndarray) -> np.ndarray:
        """Actuated joint values -> pinocchio's configuration, passive joints coupled."""
        qpos = np.zeros(self.robot.dof)
        qpos[self.optimizer.idx_pin2target] = q
        qpos[self.optimizer.idx_pin2fixed] = self.fixed
        if self.optimizer.adaptor is not None:
            qpos = self.optimizer.adaptor.forward_qpos(qpos)
        return qpos

    def points(self, q: np.ndarray) -> np.ndarray:
        """(A,) actuated joint values -> (L, 3) positions of the links in the root frame."""
        self.robot.compute_forward_kinematics(self.full_qpos(q))
        return np.stack([self.robot.get_link_pose(i)[:3, 3] for i in self.link_ids])

    def solve(self, targets: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """(N, L, 3) target points and (A,) the first frame's starting joints -> ((N, A) joints within the
        limits, (N, L) distances of the links from their targets at the solution (m), the frames where the
        optimiser stopped on an error and kept its start). Each frame starts where the last one ended."""
        q = np.clip(np.asarray(start, np.float64), self.lower, self.upper)
        solutions = np.empty((len(targets), len(self.joint_names)))
        distances = np.empty(targets.shape[:2])
        failures = 0
        for n, target in enumerate(np.asarray(targets, np.float64)):
            # the library prints an nlopt error and returns the start: keep stdout for the tools' output paths
            with contextlib.redirect_stdout(io.StringIO()) as printed:
                q = np.clip(self.optimizer.retarget(target, self.fixed, q).astype(np.float64), self.lower, self.upper)
            failures += bool(printed.getvalue())
            solutions[n] = q
            distances[n] = np.linalg.norm(self.points(q) - target, axis=-1)
        return solutions, distances, failures
