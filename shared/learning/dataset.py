"""Babbling data in memory: ragged episodes of motor-sensory samples (pure; no file I/O here).

All episodes are concatenated: episode k owns rows ``offsets[k]:offsets[k+1]`` of ``samples``
(a(t), shape (sum T, 23), see shared/body/features.py) and ``hand`` (hand position in the chest
frame, m), and, where the sim reported them, ``elbow_wrist`` (elbow and wrist in the head camera
frame, m; the arm layout's extra vision, shared/body/features.py). Per-episode fields have one row
per episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.errors import BadRequest


@dataclass
class Dataset:
    samples: np.ndarray  # (sum T, 23) float64, a(t) sampled every dt
    hand: np.ndarray  # (sum T, 3) float64, hand in the chest frame (m)
    offsets: np.ndarray  # (E + 1,) int64
    start_id: np.ndarray  # (E,) int32, index of the start pose (0 for the fixed start)
    goal: np.ndarray  # (E, 3) float64, the goal on the arc (chest frame, m)
    q_goal: np.ndarray  # (E, 5) float64, the oracle's joint goal (rad)
    seed: np.ndarray  # (E,) int64, per-episode seed
    episode_id: np.ndarray  # (E,) int64, stable id within its dataset
    dt: float = 0.05
    elbow_wrist: np.ndarray | None = None  # (sum T, 6) float64, elbow and wrist in the head frame (m); None: not recorded

    @property
    def n_episodes(self) -> int:
        return len(self.offsets) - 1

    def episode(self, k: int) -> np.ndarray:
        """Samples (T_k, 23) of episode k."""
        return self.samples[self.offsets[k]:self.offsets[k + 1]]

    def episode_hand(self, k: int) -> np.ndarray:
        return self.hand[self.offsets[k]:self.offsets[k + 1]]

    def states(self, vision: str = "hand") -> np.ndarray:
        """a(t) in the layout ``vision`` (features.VISIONS): samples (sum T, 23), or with the elbow
        and wrist appended (sum T, 29); ValueError when the data did not record them."""
        if vision == "hand":
            return self.samples
        if self.elbow_wrist is None:
            raise BadRequest("ae.vision = arm needs the elbow and wrist positions, which this dataset did "
                             "not record (babbled before the sim reported them): babble it anew", field="ae.vision")
        return np.concatenate([self.samples, self.elbow_wrist], axis=1)

    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def episode_index(self) -> np.ndarray:
        """(sum T,) episode number of every sample row."""
        return np.repeat(np.arange(self.n_episodes), self.lengths())

    def subset(self, idx: np.ndarray) -> "Dataset":
        """The episodes ``idx`` (in that order) as a new Dataset."""
        idx = np.asarray(idx, dtype=np.int64)
        lens = self.lengths()[idx]
        rows = np.concatenate([np.arange(self.offsets[k], self.offsets[k + 1]) for k in idx]) \
            if len(idx) else np.zeros(0, np.int64)
        return Dataset(self.samples[rows], self.hand[rows], np.concatenate([[0], np.cumsum(lens)]),
                       self.start_id[idx], self.goal[idx], self.q_goal[idx], self.seed[idx],
                       self.episode_id[idx], self.dt,
                       None if self.elbow_wrist is None else self.elbow_wrist[rows])

    def arrays(self) -> dict[str, np.ndarray]:
        out = dict(samples=self.samples, hand=self.hand, offsets=self.offsets, start_id=self.start_id,
                   goal=self.goal, q_goal=self.q_goal, seed=self.seed, episode_id=self.episode_id,
                   dt=np.array(self.dt))
        if self.elbow_wrist is not None:
            out["elbow_wrist"] = self.elbow_wrist
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> "Dataset":
        return cls(np.asarray(a["samples"], np.float64), np.asarray(a["hand"], np.float64),
                   np.asarray(a["offsets"], np.int64), np.asarray(a["start_id"], np.int32),
                   np.asarray(a["goal"], np.float64), np.asarray(a["q_goal"], np.float64),
                   np.asarray(a["seed"], np.int64), np.asarray(a["episode_id"], np.int64),
                   float(a["dt"]), np.asarray(a["elbow_wrist"], np.float64) if "elbow_wrist" in a else None)

    @classmethod
    def concat(cls, parts: list["Dataset"]) -> "Dataset":
        lens = np.concatenate([p.lengths() for p in parts])
        return cls(np.concatenate([p.samples for p in parts]), np.concatenate([p.hand for p in parts]),
                   np.concatenate([[0], np.cumsum(lens)]).astype(np.int64),
                   np.concatenate([p.start_id for p in parts]), np.concatenate([p.goal for p in parts]),
                   np.concatenate([p.q_goal for p in parts]), np.concatenate([p.seed for p in parts]),
                   np.concatenate([p.episode_id for p in parts]), parts[0].dt,
                   np.concatenate([p.elbow_wrist for p in parts])
                   if all(p.elbow_wrist is not None for p in parts) else None)
