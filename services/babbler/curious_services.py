"""Curious babbling through the services (issue 11): the babbler serves ``strategy: curious``.

The babbler runs the curious loop (services/babbler/curious.py, the same function as in process)
and asks each service for what it does elsewhere too:

- episodes: executed on every live sim in parallel by the babbler's own workers (run.BabbleRun,
  one batch at a time), stored atomically and announced, as for the other strategies, a killed
  sim's episode retried on another;
- learning between batches: ``reach/learner/train {dataset}``: the learner learns and stores the
  model, makes it CURRENT and announces it, as after ``reach learn``;
- competence: ``reach/planner/plan {goal, start, execute, sim, model}``: the planner plans each
  goal with the model the run learnt (``model`` pins the version, so that whatever becomes
  CURRENT meanwhile, an evaluation, a resumed run's older model, is not what is measured) and has
  sim ``sim`` execute it; its ``distance_m`` is the goal's distance. Goals are spread over the
  live sims, one planner call per sim at a time.

Why not learn and plan in the babbler itself: the learner and the planner are where those
models and that code live; the babbler stays the one that drives sims, and the model a curious
run makes is an ordinary, announced model that the planner and reacher load. Each service uses
its own configuration (as for ``reach learn`` and ``reach plan``); with the same configuration
everywhere the run gives the dataset and interest record of the run in one process for the same
seed (tests/service/test_curious_services.py).

The episodes a curious run announces say ``online: false``: the run relearns the whole model
after every batch, so the learner's online bundle updates of them (a model version every
bundle.online_batch episodes) would be superseded at once, and would cost a stored model each.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any, Callable

import numpy as np

from reach.services.babbler import curious
from reach.services.babbler.run import BabbleRun, RunParams, WorkerPool
from reach.services.common import store
from reach.shared.babbling import babble
from reach.shared.wire import codec, keys

LEARN_TIMEOUT_S = 3 * 3600.0  # one learning pass of a 2400-trajectory set takes minutes on 2 cores
PLAN_TIMEOUT_S = 120.0  # a plan and its execution in the sim


class ServiceSteps:
    """curious.Steps over Zenoh: the babbler's workers on the sims, the learner, the planner."""

    def __init__(self, babbler: Any, run: BabbleRun):
        self.babbler, self.port, self.run = babbler, babbler.port, run
        self.pool = WorkerPool(run)

    def babble(self, ds: store.DatasetStore, specs: list[babble.EpisodeSpec]) -> None:
        if specs:
            with self.run.lock:  # progress counts the episodes stored before (a resume's) too
                self.run.done = ds.done_ids()
            self.run.queue(specs)
            self.run.wait(self.pool, rediscover=self.babbler.rediscover)

    def learn(self, dataset: str) -> str:
        return self.port.call(keys.LEARNER_TRAIN, {"dataset": dataset}, timeout=LEARN_TIMEOUT_S)["version"]

    def competence(self, version: str, specs: list[babble.EpisodeSpec]) -> np.ndarray:
        sims = sorted(int(i) for s, i in self.port.alive(timeout=0.3) if s == "sim")
        if not sims:
            raise codec.MessageError("strategy", "curious babbling: no sim is alive to measure competence on")
        out = np.full(len(specs), np.inf)
        todo: queue.Queue[int] = queue.Queue()
        for k in range(len(specs)):
            todo.put(k)
        tries: dict[int, int] = {}
        failed: list[Exception] = []

        def worker(sim: int) -> None:
            while not failed:
                try:
                    k = todo.get_nowait()
                except queue.Empty:
                    return
                s = specs[k]
                msg = dict(goal={"target": s.goal}, start={"joints": s.q_start}, execute=True, sim=sim,
                           record=False, model=version)
                try:
                    out[k] = float(self.port.call(keys.PLANNER_PLAN, msg, timeout=PLAN_TIMEOUT_S)["distance_m"])
                except codec.RemoteError as e:
                    if e.code == "unreachable":  # no learned hand near the goal: inf, capped by the interest model
                        continue
                    if e.code != "no_sim":
                        failed.append(e)
                        return
                    self._retry(k, e, tries, todo, failed)
                    return  # this sim is gone; the others take its goals
                except Exception as e:  # the planner did not answer in time: once more elsewhere
                    self._retry(k, e, tries, todo, failed)
                    return

        threads = [threading.Thread(target=worker, args=(i,), daemon=True, name=f"curious-sim-{i}") for i in sims]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if failed:
            raise failed[0]
        if not todo.empty():
            raise RuntimeError(f"curious babbling: {todo.qsize()} competence reaches left and no sim to run them")
        return out

    def _retry(self, k: int, e: Exception, tries: dict[int, int], todo: queue.Queue, failed: list) -> None:
        tries[k] = tries.get(k, 0) + 1
        if tries[k] > self.babbler.cfg.babble.retries:
            failed.append(RuntimeError(f"competence reach {k} failed {tries[k]} times: {e}"))
        else:
            todo.put(k)


def serve(babbler: Any, params: RunParams, batch: int, progress: Callable[[int, int], None],
          rerun_log: Callable | None = None) -> dict[str, Any]:
    """A curious run for the babbler's ``reach/babbler/run``; its reply (the other strategies'
    fields, ``max_arc_error_m`` of the starts, plus ``batches`` and the last ``model``)."""
    ds = store.DatasetStore(babbler.home, params.name())
    run = BabbleRun(babbler.cfg, babbler.home, params, progress=progress, rerun_log=rerun_log,
                    announce=lambda ep: babbler.port.publish(keys.BABBLER_EPISODE, {**ep, "online": False}))
    before = ds.done_ids()
    t0 = time.monotonic()
    rec = curious.run_curious(babbler.cfg, babbler.home, params.episodes, params.starts, params.seed, batch,
                              steps=ServiceSteps(babbler, run))
    seconds = time.monotonic() - t0
    new = len(ds.done_ids() - before)
    return dict(dataset=ds.name, episodes=params.episodes, new=new, seconds=seconds,
                eps_per_s=new / seconds if seconds > 0 else 0.0, retried=run.retried,
                max_arc_error_m=run.max_arc_error, batches=len(rec["batches"]),
                model=rec["batches"][-1]["model"] if rec["batches"] else None)
