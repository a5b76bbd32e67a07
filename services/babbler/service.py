"""The babbler service: babbles on every live sim in parallel.

    reach/babbler/run       {episodes, starts, seed, kind?: babble.KINDS,
                             strategy?: paper|chained|random-start|curious, chain_length?, curious_batch?} (train
                             only; default: babble.strategy, babble.chain_length, babble.curious_batch)
                            -> {dataset, episodes, new, seconds, eps_per_s, retried, max_arc_error_m
                                [, batches, model: curious]}
                            curious: batch by batch, learning and measuring competence through the
                            learner and the planner (services/babbler/curious_services.py)
    reach/babbler/progress  {dataset, done, total} while a run goes on
    reach/babbler/episode   every stored episode (after it is on disk): {dataset, episode_id, start_id,
                            goal, q_goal, seed, samples, hand}
"""

from __future__ import annotations

import time
from typing import Any

from reach.services.babbler.run import BabbleRun, RunParams, WorkerPool
from reach.services.common import viz
from reach.services.common.service import Port, Service
from reach.services.common.supervise import home_dir
from reach.shared import config
from reach.shared.babbling import babble, strategies
from reach.shared.wire import codec, keys

RUN = codec.Schema(required={"episodes": codec.Scalar(int, lo=1, hi=100000), "starts": codec.Scalar(int)},
                   # numpy's generators take no negative seed (fuzzing found it an internal error)
                   optional={"seed": codec.Scalar(int, lo=0, hi=2**63 - 1), "kind": codec.Scalar(str, babble.KINDS),
                             **codec.schema_of_keys(strategies.FLAGS)})  # babble.strategy's choices and bounds

PROGRESS_PERIOD_S = 0.05  # progress messages at most this often (and the last one always)


class BabblerService(Service):
    name = "babbler"
    description = "motor babbling on all live sims"

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.BABBLER_RUN: (RUN, "run")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.BABBLER_PROGRESS: "{dataset, done, total} while a run goes on (may drop)",
                keys.BABBLER_EPISODE: "{dataset, episode_id, start_id, goal, q_goal, seed, samples, hand"
                                      "[, online: false (curious)]} each episode once it is stored"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.home = home_dir(cfg)

    def rediscover(self, pool: WorkerPool) -> None:
        """Give every live sim an executor (sims restarted by supervisord rejoin here)."""
        for service, inst in self.port.alive(timeout=0.3):
            if service == "sim":
                key = keys.sim(inst, "execute")
                pool.add(f"sim-{inst}", lambda cmd, start, key=key: self.port.call(
                    key, {"cmd": cmd, "start": start}, timeout=60.0))

    def run(self, req: dict[str, Any]) -> dict[str, Any]:
        cfg = self.cfg
        starts = req["starts"]
        if starts not in (1, cfg.task.n_starts):
            raise codec.MessageError("starts", f"1 or {cfg.task.n_starts}, got {starts}")
        kind = req.get("kind", "train")
        seed = req.get("seed", cfg.babble.seed if kind == "train" else cfg.babble.test_seed)
        # test sets start as the paper's; a strategy asked for one is refused (RunParams names the field)
        strategy = req.get("strategy", cfg.babble.strategy if kind == "train" else "paper")
        params = RunParams(kind, req["episodes"], starts, seed, strategy, req.get("chain_length", cfg.babble.chain_length))
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.monotonic()
            if now - last[0] > PROGRESS_PERIOD_S or done == total:
                last[0] = now
                self.port.publish(keys.BABBLER_PROGRESS, dict(dataset=params.name(), done=done, total=total),
                                  reliable=False)

        rec = viz.Recorder.from_env(f"babble-{params.name()}")
        if params.strategy == "curious":
            from reach.services.babbler import curious_services
            try:
                out = curious_services.serve(self, params, req.get("curious_batch", cfg.babble.curious_batch), progress,
                                             rec.babble_episode if rec else None)
            finally:
                if rec:
                    rec.close()
            self.log.info("babble %s: %d curious episodes (%d new) in %d batches, %.1f s", out["dataset"],
                          out["episodes"], out["new"], out["batches"], out["seconds"])
            return out
        b = BabbleRun(cfg, self.home, params, progress=progress,
                      announce=lambda ep: self.port.publish(keys.BABBLER_EPISODE, ep),
                      rerun_log=rec.babble_episode if rec else None)
        t0 = time.monotonic()
        new = b.prepare()
        self.log.info("babble %s: %d episodes to do", params.name(), new)
        b.wait(WorkerPool(b), rediscover=self.rediscover)
        s = b.finish(t0, new)
        if rec:
            rec.close()
        self.log.info("babble %s: %d episodes (%d new) in %.1f s, %d retried", s.dataset, s.episodes, s.new,
                      s.seconds, s.retried)
        return dict(dataset=s.dataset, episodes=s.episodes, new=s.new, seconds=s.seconds, eps_per_s=s.eps_per_s,
                    retried=s.retried, max_arc_error_m=s.max_arc_error_m)
