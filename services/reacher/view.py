"""The live reach in rerun: hand, target, current neuron and the goal's spreading front.

Entities (services/common/viz.py names the rest):
    world/live/target    the goal the loop is reaching for (red); cleared when it is removed
    world/live/hand      the hand the sim streams (what the robot sees, blue), and its trail
                         world/live/hand/trail over the reach
    world/live/neuron    the current neuron's decoded hand (white): what the sensed state was read as
    world/live/front     the neurons the goal's activity reached, at their decoded hands, coloured
                         by wave (the arrival time of the spreading: early = red, late = blue);
                         logged when a goal is set or changed
    live/distance_m      seen hand to target (m), and live/phase as text
Timelines: ``live_step`` (control steps, counted across reaches) and ``reach`` (the reach number).

Logging runs on a thread of its own with a short backlog: the control loop never waits for
rerun; when rerun falls behind, steps go unlogged (a front never is: it is rare and says the most).
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from reach.services.common import viz

log = logging.getLogger("reach.reacher.view")
BACKLOG = 8  # logged steps that may wait for rerun before further steps are dropped
RED, BLUE, WHITE = (255, 40, 40, 255), (60, 90, 230, 255), (255, 255, 255, 255)


class LiveView:
    def __init__(self, rec: viz.Recorder) -> None:
        self.rec = rec
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="reacher-rerun")
        self.slots = threading.BoundedSemaphore(BACKLOG)
        self.k = 0  # live_step, across reaches
        self.trail: list[np.ndarray] = []
        self.dropped = 0

    def front(self, model: Any, neurons: np.ndarray, waves: np.ndarray, reach: int) -> None:
        """The goal's active ``neurons`` (n,) and their arrival ``waves`` (n,); subsampled to
        viz.PLAN_POINTS by the neurons' hash (the same neurons every time)."""
        self.pool.submit(self._log, self._front, model, neurons, waves, self.k, reach)

    def step(self, st: dict[str, Any], neuron_hand: np.ndarray | None) -> None:
        """One status of the loop (shared/planning/live.py's Status) and the current neuron's
        decoded hand (3,) or None."""
        self.k += 1
        if st.get("hand") is not None:
            self.trail.append(np.asarray(st["hand"], np.float32))
        if not self.slots.acquire(blocking=False):
            self.dropped += 1
            return
        self.pool.submit(self._log_step, dict(st), neuron_hand, np.array(self.trail), self.k)

    def new_reach(self) -> None:
        self.trail = []

    # -- on the rerun thread --------------------------------------------------------------------
    def _time(self, k: int, reach: int | None) -> None:
        self.rec.time("live_step", k)
        if reach is not None:
            self.rec.time("reach", reach)

    def _front(self, model: Any, neurons: np.ndarray, waves: np.ndarray, k: int, reach: int) -> None:
        rows, keep = viz.sample_rows(model.connected, neurons, self.rec.plan_points)
        hands = np.asarray(model.hand[rows], np.float32)
        w = np.asarray(waves, np.float64)[keep]
        colors = viz.colormap(1.0 - viz.unit(w)) if w.size else None  # early waves red
        self._time(k, reach)
        self.rec.rec.log("world/live/front", self.rec.rr.Points3D(hands, colors=colors, radii=0.003))

    def _log_step(self, st: dict[str, Any], neuron_hand: np.ndarray | None, trail: np.ndarray, k: int) -> None:
        try:
            rr = self.rec.rr
            self._time(k, st.get("reach"))
            if st.get("target") is not None:
                self.rec.point("world/live/target", st["target"], RED)
            else:
                self.rec.rec.log("world/live/target", rr.Clear(recursive=False))
            if st.get("hand") is not None:
                self.rec.point("world/live/hand", st["hand"], BLUE, radius=0.008)
            if len(trail) >= 2:
                self.rec.path3d("world/live/hand/trail", trail, BLUE, radius=0.002)
            if neuron_hand is not None:
                self.rec.point("world/live/neuron", neuron_hand, WHITE, radius=0.006)
            if st.get("distance_m") is not None:
                self.rec.scalar("live/distance_m", st["distance_m"])
            self.rec.rec.log("live/phase", rr.TextLog(str(st.get("phase"))))
        except Exception as e:  # never let visualisation break reaching
            log.warning("rerun logging failed: %s", e)
        finally:
            self.slots.release()

    def _log(self, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except Exception as e:
            log.warning("rerun logging failed: %s", e)

    def close(self) -> None:
        self.pool.shutdown(wait=True)
        self.rec.close()
