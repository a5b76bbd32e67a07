"""Collision checks of joint configurations against a scene, for the planning baselines.

A configuration q (5,) rad (J0..J4; the wrist held at 0, as in the Sim) is *valid* in a scene
when no arm geom (the 7 link geoms and the palm, ``robot.ARM_GEOMS``) comes within the scene's
clearance margin (m) of an obstacle. Only arm-obstacle pairs count, as in the Sim: the arm does
not collide with itself or the torso.

How: the scene's model (``robot.load_model``) with every obstacle's geom margin set to the
clearance, so MuJoCo's own collision pipeline (``mj_kinematics`` + ``mj_collision``: broad phase,
then the exact narrow phase of each pair) reports a contact for every pair closer than the
margin. Measured on this machine's shared cores (3000 random configurations): ~43 000 checks/s
with one sphere, ~45 000 with eight (the broad phase drops far pairs), the same verdicts as a
full mj_forward; per-pair ``mj_geomDistance`` calls from Python (``clearance``, the distance
itself, for tests and reports) run ~9 500/s with one obstacle and agree with is_valid on all 1000.
"""

from __future__ import annotations

import mujoco
import numpy as np

from reach.shared.body import arm, robot
from reach.shared.body.scene import Scene
from reach.shared.config import RobotConf

N_J = arm.N_ACTIVE


class CollisionChecker:
    """Validity of configurations in one scene. Holds its own MjModel/MjData: not thread-safe."""

    def __init__(self, robot_conf: RobotConf, scene: Scene | None, margin: float | None = None):
        """margin (m): the clearance; None: scene.margin."""
        self.scene = scene if scene else Scene()
        self.margin = float(self.scene.margin if margin is None else margin)
        self.model = robot.load_model(robot_conf, self.scene if self.scene else None)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_geoms = np.array([m.geom(g).id for g in robot.ARM_GEOMS])
        self.obstacle_geoms = np.array([m.geom(f"obstacle_{i}").id for i in range(len(self.scene.obstacles))],
                                       dtype=int)
        # A contact is generated for a pair closer than max(margin1, margin2): the obstacles carry it.
        m.geom_margin[self.obstacle_geoms] = self.margin
        m.geom_gap[self.obstacle_geoms] = 0.0
        self.checks = 0  # number of is_valid calls (for the benchmark)

    def _pose(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:N_J] = q
        d.qpos[N_J:] = 0.0
        mujoco.mj_kinematics(self.model, d)

    def is_valid(self, q: np.ndarray) -> bool:
        """True if the arm at q (5,) rad keeps the clearance from every obstacle."""
        self.checks += 1
        if not len(self.obstacle_geoms):
            return True
        self._pose(q)
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon == 0

    def valid_batch(self, q: np.ndarray) -> np.ndarray:
        """(K,) bool for q (K, 5) rad."""
        return np.array([self.is_valid(qk) for qk in np.atleast_2d(q)], dtype=bool)

    def clearance(self, q: np.ndarray, distmax: float = 1.0) -> float:
        """Smallest signed distance (m) between an arm geom and an obstacle at q (5,) rad
        (< 0: penetration; distmax if none is closer than distmax, or no obstacle)."""
        self._pose(q)
        best = distmax
        fromto = np.zeros(6)
        for g1 in self.arm_geoms:
            for g2 in self.obstacle_geoms:
                best = min(best, mujoco.mj_geomDistance(self.model, self.data, int(g1), int(g2), distmax, fromto))
        return float(best)

    def touching_links(self, q: np.ndarray) -> tuple[str, ...]:
        """Names of the arm bodies within the clearance of an obstacle at q (5,) rad."""
        if not self.is_valid(q):
            d, m = self.data, self.model
            arm = set(int(g) for g in self.arm_geoms)
            bodies = {int(m.geom_bodyid[g]) for pair in zip(d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon])
                      for g in pair if int(g) in arm}
            return tuple(m.body(b).name for b in sorted(bodies))
        return ()
