"""The babbler service (python -m reach.services.babbler): babbles on every live sim in parallel.

    reach/babbler/run       {episodes, starts, seed, kind?: train|test|heldout|offarc}
                            -> {dataset, episodes, new, seconds, eps_per_s, retried, max_arc_error_m}
    reach/babbler/progress  {dataset, done, total} while a run goes on
    reach/babbler/episode   every stored episode (after it is on disk): {dataset, episode_id, start_id,
                            goal, q_goal, seed, samples, hand}
"""

from __future__ import annotations

import time

from reach.services.babbler.run import BabbleRun, RunParams, WorkerPool
from reach.services.common import viz
from reach.services.common.cli_args import service_main
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import Service, alive, call
from reach.shared.babbling import babble
from reach.shared.wire import codec, keys

RUN = codec.Schema(required={"episodes": codec.Scalar(int, lo=1, hi=100000), "starts": codec.Scalar(int)},
                   optional={"seed": codec.Scalar(int), "kind": codec.Scalar(str, babble.KINDS)})


def build(cfg) -> Service:
    svc = Service(cfg, "babbler")
    home = home_dir(cfg)

    def run(req: dict) -> dict:
        starts = req["starts"]
        if starts not in (1, cfg.task.n_starts):
            raise codec.MessageError("starts", f"1 or {cfg.task.n_starts}, got {starts}")
        kind = req.get("kind", "train")
        seed = req.get("seed", cfg.babble.seed if kind == "train" else cfg.babble.test_seed)
        params = RunParams(kind, req["episodes"], starts, seed)
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.monotonic()
            if now - last[0] > 0.05 or done == total:
                last[0] = now
                svc.publish(keys.BABBLER_PROGRESS, dict(dataset=params.name(), done=done, total=total), reliable=False)

        rec = viz.Recorder.from_env(f"babble-{params.name()}")
        b = BabbleRun(cfg, home, params, progress=progress,
                      announce=lambda ep: svc.publish(keys.BABBLER_EPISODE, ep),
                      rerun_log=rec.babble_episode if rec else None)
        t0 = time.monotonic()
        new = b.prepare()
        svc.log.info("babble %s: %d episodes to do", params.name(), new)

        def rediscover(pool: WorkerPool) -> None:
            for service, inst in alive(svc.session, timeout=0.3):
                if service == "sim":
                    key = keys.sim(inst, "execute")
                    pool.add(f"sim-{inst}", lambda cmd, start, key=key: call(
                        svc.session, key, {"cmd": cmd, "start": start}, timeout=60.0))

        b.wait(WorkerPool(b), rediscover=rediscover)
        s = b.finish(t0, new)
        if rec:
            rec.close()
        svc.log.info("babble %s: %d episodes (%d new) in %.1f s, %d retried", s.dataset, s.episodes, s.new,
                     s.seconds, s.retried)
        return dict(dataset=s.dataset, episodes=s.episodes, new=s.new, seconds=s.seconds, eps_per_s=s.eps_per_s,
                    retried=s.retried, max_arc_error_m=s.max_arc_error_m)

    svc.handle(keys.BABBLER_RUN, RUN, run)
    return svc


def main() -> None:
    service_main("babbler", "motor babbling on all live sims", build)

if __name__ == "__main__":
    main()
