"""One babble run: plan every episode, execute it on whichever sim is free, store, announce.

Executors are plain callables ``execute(cmd, start) -> dict`` (the sim's reply), so the same run
drives sims over Zenoh (the service) or a Sim object in this process (the evaluator's fast path).
A failed execution (a sim killed mid-episode, a timeout) puts the episode back in the queue for
another sim or for the same sim once supervisord has restarted it; a stored episode is never
redone, and episodes are a pure function of (seed, id), so the dataset stays consistent.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from reach.services.common.store import DatasetStore
from reach.shared.babbling import babble, start_sets, strategies, task
from reach.shared.config import BabbleConf, Config, to_dict

log = logging.getLogger("reach.babbler")

Executor = Callable[[np.ndarray, np.ndarray], dict[str, Any]]


@dataclass
class RunParams:
    kind: str  # babble.KINDS: train | test | heldout | offarc | offarc5 | jittered | pushed
    episodes: int
    starts: int
    seed: int
    strategy: str = "paper"  # babble.strategy: paper | chained | random-start (train only)
    chain_length: int = BabbleConf().chain_length  # chained: episodes per chain (ignored otherwise)

    def __post_init__(self) -> None:
        strategies.check(self.strategy, self.chain_length, self.kind)  # BadRequest naming the field

    @classmethod
    def of(cls, cfg: Config, kind: str, episodes: int, starts: int, seed: int) -> "RunParams":
        """The run the configuration asks for: training sets with cfg's babble.strategy and
        chain_length, test sets as the paper's."""
        if kind != "train":
            return cls(kind, episodes, starts, seed)
        return cls(kind, episodes, starts, seed, cfg.babble.strategy, cfg.babble.chain_length)

    def name(self) -> str:
        """The dataset's name: ``train-s8-n2400-seed1`` for the paper's strategy (the name datasets
        had before there were strategies), ``train-chained20-s8-...``, ``train-random-start-s8-...``:
        a dataset of one strategy never resumes or overwrites another's."""
        how = {"paper": "", "chained": f"-chained{self.chain_length}"}.get(self.strategy, f"-{self.strategy}")
        return f"{self.kind}{how}-s{self.starts}-n{self.episodes}-seed{self.seed}"

    def stored(self) -> dict[str, Any]:
        """What params.json records of the strategy: nothing for paper (so that a paper dataset
        stored before strategies existed still resumes), else the strategy (and chain_length)."""
        if self.strategy == "paper":
            return {}
        if self.strategy == "chained":
            return dict(strategy=self.strategy, chain_length=self.chain_length)
        return dict(strategy=self.strategy)


@dataclass
class RunSummary:
    dataset: str
    episodes: int
    new: int
    seconds: float
    retried: int
    max_arc_error_m: float
    manifest: dict[str, Any] = field(default_factory=dict)

    @property
    def eps_per_s(self) -> float:
        return self.new / self.seconds if self.seconds > 0 else 0.0


def starts_for(cfg: Config, p: RunParams) -> np.ndarray:
    held = start_sets.base_kind(p.kind) == "heldout"
    return babble.general_starts(cfg, p.starts) if held else babble.start_poses(cfg, p.starts)


def episode_record(cfg: Config, spec: babble.EpisodeSpec, reply: dict[str, Any]) -> dict[str, Any]:
    rec = dict(samples=np.asarray(reply["samples"]), hand=np.asarray(reply["hand"]), start_id=spec.start_id,
               goal=spec.goal, q_goal=spec.plan.q_goal, seed=spec.seed, episode_id=spec.episode_id)
    if "elbow_wrist" in reply:  # ae.vision = arm's extra vision (a sim older than it sends none)
        rec["elbow_wrist"] = np.asarray(reply["elbow_wrist"])
    return rec


# the hand positions of an episode that lie on the arc: first and last (random-start: the last, it
# starts off the arc by design; curious: the first, its goals lie around the arc by design)
ON_ARC_ROWS = {"random-start": [-1], "curious": [0]}


def arc_error(cfg: Config, hand: np.ndarray, strategy: str = "paper") -> float:
    """Largest distance (m) from the arc of the hand positions (T, 3) that lie on it (ON_ARC_ROWS)."""
    return float(np.max(task.distance_to_arc(cfg, hand[ON_ARC_ROWS.get(strategy, [0, -1])])))


class WorkerPool:
    """Threads that execute episodes; new executors can join while the run goes on."""

    def __init__(self, run: "BabbleRun"):
        self.run = run
        self.threads: dict[str, threading.Thread] = {}

    def add(self, name: str, execute: Executor) -> None:
        t = self.threads.get(name)
        if t is not None and t.is_alive():
            return
        t = threading.Thread(target=self.run.worker, args=(name, execute), daemon=True, name=f"babble-{name}")
        self.threads[name] = t
        t.start()

    def alive(self) -> int:
        return sum(t.is_alive() for t in self.threads.values())


class BabbleRun:
    def __init__(self, cfg: Config, home, params: RunParams, progress: Callable[[int, int], None] | None = None,
                 announce: Callable[[dict[str, Any]], None] | None = None, rerun_log: Callable | None = None):
        self.cfg, self.params = cfg, params
        self.store = DatasetStore(home, params.name())
        self.progress, self.announce, self.rerun_log = progress, announce, rerun_log
        self.q_starts = starts_for(cfg, params)
        self.todo: queue.Queue[int] = queue.Queue()
        self.lock = threading.Lock()
        self.done: set[int] = set()
        self.wanted: set[int] = set()  # the ids this run is to store (all of them; curious: so far)
        self.specs: dict[int, babble.EpisodeSpec] = {}
        self.attempts: dict[int, int] = {}
        self.retried = 0
        self.max_arc_error = 0.0
        self.error: str | None = None
        self.failure: Exception | None = None  # a write that failed (a full disk): the run stops with it
        self.stop = threading.Event()

    def prepare(self) -> int:
        """Record parameters, find what is already stored, queue the rest; returns #todo."""
        strategies.check_pure(self.params.strategy)  # curious: services/babbler/curious_services.py
        self.store.write_params(dict(kind=self.params.kind, episodes=self.params.episodes, starts=self.params.starts,
                                     seed=self.params.seed, task=to_dict(self.cfg)["task"],
                                     babble={k: v for k, v in to_dict(self.cfg)["babble"].items()
                                             if k in ("via_points", "via_sigma")}, **self.params.stored(),
                                     **self.offsets()))
        self.store.repair()
        self.done = self.store.done_ids() & set(range(self.params.episodes))
        todo = [i for i in range(self.params.episodes) if i not in self.done]
        # plan everything up front with the vectorised IK (per-episode planning cost 9 ms)
        return self.queue(babble.episode_specs(self.cfg, self.params.seed, todo, self.q_starts, self.params.kind,
                                               self.params.strategy, self.params.chain_length))

    def queue(self, specs: list[babble.EpisodeSpec]) -> int:
        """Add planned episodes to do (a curious run: one batch at a time, after ``prepare``'s
        bookkeeping is done by its caller); returns how many were added. ``wait`` again after it."""
        self.stop.clear()
        with self.lock:
            for s in specs:
                self.specs[s.episode_id] = s
                self.wanted.add(s.episode_id)
        for s in specs:
            self.todo.put(s.episode_id)
        return len(specs)

    def offsets(self) -> dict[str, Any]:
        """offarc5: its offsets (m), recorded so that a set of other offsets under its name is refused
        (offarc's are not recorded: its sets were stored before, and must still resume)."""
        if self.params.kind != "offarc5":
            return {}
        return {"off_arc5_offsets": list(self.cfg.eval.off_arc5_offsets)}

    def worker(self, name: str, execute: Executor) -> None:
        """Pull episodes until none are left; give an episode back if its execution fails."""
        while not self.stop.is_set():
            try:
                i = self.todo.get(timeout=0.2)
            except queue.Empty:
                if self.finished():
                    return
                continue
            spec = self.specs[i]
            try:
                reply = execute(spec.plan.cmd, spec.q_start)
            except Exception as e:  # a sim died or timed out: retry elsewhere / later
                with self.lock:
                    self.attempts[i] = self.attempts.get(i, 0) + 1
                    self.retried += 1
                    too_many = self.attempts[i] > self.cfg.babble.retries
                if too_many:
                    self.error = f"episode {i} failed {self.attempts[i]} times: {e}"
                    self.stop.set()
                    return
                log.warning("%s: episode %d failed (%s); requeued", name, i, e)
                self.todo.put(i)
                return  # this executor is suspect: the pool re-adds it once its sim is back
            rec = episode_record(self.cfg, spec, reply)
            err = arc_error(self.cfg, rec["hand"], self.params.strategy)
            try:
                self.store.write_episode(rec)  # on disk first ...
            except Exception as e:  # a full disk: what is stored stays, the run stops and says why
                self.failure = e
                self.stop.set()
                return
            with self.lock:
                self.done.add(i)
                self.max_arc_error = max(self.max_arc_error, err)
                n = len(self.done)
            if self.announce:  # ... then announced
                self.announce(dict(dataset=self.store.name, **rec))
            if self.rerun_log:
                self.rerun_log(rec)
            if self.progress:
                self.progress(n, self.params.episodes)

    def finished(self) -> bool:
        with self.lock:
            return self.wanted <= self.done

    def wait(self, pool: WorkerPool, rediscover: Callable[[WorkerPool], None] | None = None,
             timeout: float = 3600.0) -> None:
        deadline = time.monotonic() + timeout
        while not self.finished() and not self.stop.is_set():
            if rediscover:
                rediscover(pool)
            elif pool.alive() == 0:
                raise RuntimeError("no executor left")
            if time.monotonic() > deadline:
                raise TimeoutError("babble run timed out")
            time.sleep(0.2)
        self.stop.set()
        if self.failure is not None:
            raise self.failure
        if self.error:
            raise RuntimeError(self.error)

    def finish(self, t0: float, new: int) -> RunSummary:
        manifest = self.store.pack(self.cfg.task.dt)
        return RunSummary(self.store.name, manifest["n_episodes"], new, time.monotonic() - t0, self.retried,
                          self.max_arc_error, manifest)


def run_local(cfg: Config, home, params: RunParams, n_sims: int = 1, progress=None) -> RunSummary:
    """Babble in this process with ``n_sims`` Sim objects (MuJoCo releases the GIL while stepping)."""
    from reach.shared.body.sim import Sim
    run = BabbleRun(cfg, home, params, progress=progress)
    t0 = time.monotonic()
    new = run.prepare()
    pool = WorkerPool(run)
    for k in range(n_sims):
        sim = Sim(cfg)

        def execute(cmd, start, sim=sim):
            return sim.execute(cmd, start=start).as_dict()

        pool.add(f"local-{k}", execute)
    run.wait(pool)
    return run.finish(t0, new)
