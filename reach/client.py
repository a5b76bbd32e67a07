"""A small client of the running services, for notebooks and scripts (and the ``reach`` CLI).

    from reach.client import connect
    with connect(router="tcp/127.0.0.1:7447") as c:      # or connect(cfg)
        out = c.plan([0.45, 0.35, 0.084], execute=True)   # the planner's reply (numpy arrays inside)
        c.babble(episodes=700, starts=8, progress=lambda done, total, stage: print(done, total))

Requests are checked here before they are sent (the same schema and configuration rules the
services apply), so a bad argument fails at once with a BadRequest naming the field. Errors are
ReachError subclasses: ``NoRouter`` (no Zenoh router to connect to), ``NoService`` (no service
answers on the key), ``ServiceError`` (an error reply; ``code`` and ``field`` are the remote ones),
``Busy`` (a ServiceError: the service's queue is full, retry after ``retry_after_s`` s).
A ``progress`` callback gets ``(done, total, stage)`` from the service's progress messages, each
None when the message leaves it out; it runs on a Zenoh thread, so it must not block.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from reach.shared import config
from reach.shared.config import Config
from reach.shared.errors import BadRequest, ReachError
from reach.shared.wire import codec, keys

Progress = Callable[[int | None, int | None, str | None], None]

# Reply timeouts, s: a babble or an experiment run can take hours.
TIMEOUTS = {"plan": 60.0, "babble": 6 * 3600.0, "learn": 3600.0, "experiment": 12 * 3600.0, "sim": 30.0}


class NoRouter(ReachError):
    """No Zenoh router answered within the connect timeout."""

    code = "no_router"


class NoService(ReachError):
    """No service answered on a key (none is up, or it did not reply in time)."""

    code = "no_service"


class ServiceError(ReachError):
    """An error reply from a service; ``code`` and ``field`` are the ones it sent."""

    def __str__(self) -> str:
        return f"[{self.code}] {self.message}"


class Busy(ServiceError):
    """The service's queue is full (code ``busy``): nothing was done; retry after
    ``retry_after_s`` seconds, the service's hint."""

    code = "busy"

    def __init__(self, message: str, retry_after_s: float | None = None) -> None:
        super().__init__(message, code="busy")
        self.retry_after_s = retry_after_s


# --- requests (pure: checked here, no session needed) -------------------------------------------

def _checked(spec: Any, value: Any, where: str) -> Any:
    try:
        return spec.check(value, where)
    except codec.MessageError as e:
        raise BadRequest(str(e), field=e.field) from None


def plan_request(target: Sequence[float], start: Sequence[float] | None = None, params: dict | None = None,
                 execute: bool = False, scene: dict | None = None) -> dict[str, Any]:
    """The planner's request: ``target`` (3,) m in the chest frame, ``start`` (5,) joints in rad (None:
    the sim's current state), ``params`` PlanConf fields for this plan only (checked against
    ``codec.schema_of(PlanConf)``), ``execute`` on sim 0."""
    req: dict[str, Any] = {"goal": {"target": _checked(codec.Array((3,)), list(target), "goal.target").tolist()},
                           "execute": bool(execute)}
    if start is not None:
        req["start"] = {"joints": _checked(codec.Array((5,)), list(start), "start.joints").tolist()}
    if params:
        req["params"] = _checked(codec.schema_of(config.PlanConf), dict(params), "params")
    if scene:  # {obstacles: [...], margin?: m}: checked by the scene parser, which names the field
        from reach.shared.body.scene import scene_from_obstacles
        req.update(scene_from_obstacles(scene.get("obstacles"), scene.get("margin", 0.01)).to_dict())
    return req


def babble_request(cfg: Config, kind: str = "train", episodes: int | None = None, starts: int = 1,
                   seed: int | None = None, strategy: str | None = None,
                   chain_length: int | None = None) -> dict[str, Any]:
    """The babbler's request, with the configuration's defaults: ``episodes`` (train: babble.episodes;
    test sets: the paper's sizes), ``seed`` (babble.seed for training, babble.test_seed otherwise);
    ``starts`` 1 or task.n_starts; ``kind`` babble.KINDS; ``strategy`` paper | chained |
    random-start | curious and ``chain_length`` (babble.strategy, babble.chain_length; training sets
    only: a training request always says its strategy, so the babbler's own default never applies;
    curious: babble.curious_batch too)."""
    from reach.shared.babbling import babble, strategies
    if kind not in babble.KINDS:
        raise BadRequest(f"kind: unknown kind {kind!r} ({'|'.join(babble.KINDS)})", field="kind")
    asked = dict(strategy=strategy, chain_length=chain_length)
    # 1 or task.n_starts; the strategy's choices and bounds (errors name babble.strategy / babble.chain_length)
    cfg = config.override(cfg, [config.assignment("babble.starts", starts)]
                          + config.flag_overrides(asked, strategies.FLAGS))
    if kind != "train" and strategy not in (None, "paper"):
        strategies.check(strategy, cfg.babble.chain_length, kind)  # refused, naming the field
    if episodes is not None and (not isinstance(episodes, int) or episodes < 1):  # 0 must not mean the default
        raise BadRequest(f"episodes: expected an integer >= 1, got {episodes!r}", field="episodes")
    if seed is None:
        seed = cfg.babble.seed if kind == "train" else cfg.babble.test_seed
    episodes = episodes or (cfg.babble.episodes if kind == "train" else
                            cfg.babble.test_goals_one_start if starts == 1 else
                            cfg.babble.test_goals_per_start * starts)
    req = dict(episodes=episodes, starts=starts, seed=seed, kind=kind)
    if kind == "train":
        req["strategy"] = cfg.babble.strategy
        if cfg.babble.strategy == "chained":
            req["chain_length"] = cfg.babble.chain_length
        if cfg.babble.strategy == "curious":
            req["curious_batch"] = cfg.babble.curious_batch
    return req


def learn_request(cfg: Config, dataset: str | None = None, *, latent_dim: int | None = None, phi: int | None = None,
                  resolution_factor: float | None = None, variant: str | None = None,
                  set: list[str] | None = None) -> dict[str, Any]:
    """The learner's request: a dataset (None: the newest training set) and the learning parameters
    that differ from the configuration (config.LEARN_FLAGS, ``set``: more ``section.key=value``);
    checked against the configuration's rules first."""
    flags = dict(latent_dim=latent_dim, phi=phi, resolution_factor=resolution_factor, variant=variant)
    config.override(cfg, config.flag_overrides(flags) + list(set or []))
    req = {k: v for k, v in dict(dataset=dataset, **flags).items() if v is not None}
    if set:
        req["set"] = list(set)
    return req


def experiment_request(names: Sequence[str], quick: bool = False, out: str | None = None,
                       seeds: Sequence[int] | None = None, sizes: dict[str, int] | None = None) -> dict[str, Any]:
    """The evaluator's request: experiments E1..E6, E3 (= E3a + E3b), E5b or all; ``out`` its run
    folder; ``seeds``: babbling seeds to repeat the experiments with (the report gives the spread);
    ``sizes``: {train?, test?} trajectories, in place of every named experiment's own."""
    if isinstance(names, str) or not names or not all(isinstance(n, str) for n in names):
        raise BadRequest("experiments: expected a non-empty list of names (E1..E6, E3, all)", field="experiments")
    req: dict[str, Any] = dict(experiments=list(names), quick=bool(quick))
    if out is not None:  # the evaluator takes absolute folders only (it does not know our cwd)
        req["out"] = str(Path(out).resolve())
    if seeds:
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
            raise BadRequest("seeds: expected a list of integers", field="seeds")
        req["seeds"] = list(seeds)
    if sizes:
        bad = [k for k, v in sizes.items() if k not in ("train", "test") or isinstance(v, bool)
               or not isinstance(v, int) or v < 1]
        if bad:
            raise BadRequest(f"sizes: expected {{train, test}} positive integers, got {sizes}", field="sizes")
        req["sizes"] = dict(sizes)
    return req


# --- the client -------------------------------------------------------------------------------

def connect(cfg: Config | None = None, *, router: str | None = None, connect_timeout_ms: int = 5000) -> Client:
    """A Client over a new Zenoh session to ``router`` (default: the configuration's zenoh.router).

    ``connect_timeout_ms``: how long to wait for the router (-1: forever); NoRouter after that."""
    import zenoh
    from reach.services.common.zenoh_io import open_session
    cfg = config.load() if cfg is None else cfg
    if router is not None:
        cfg = dataclasses.replace(cfg, zenoh=dataclasses.replace(cfg.zenoh, router=router))
    try:
        session = open_session(cfg, connect_timeout_ms=connect_timeout_ms)
    except zenoh.ZError:
        raise NoRouter(f"no router at {cfg.zenoh.router}: run `reach up` (no Zenoh router answered within "
                       f"{connect_timeout_ms} ms)") from None
    return Client(cfg, session)


class Client:
    """Calls to the services over one Zenoh session; a context manager that closes it."""

    def __init__(self, cfg: Config, session: Any) -> None:
        self.cfg, self.session = cfg, session

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None

    def call(self, key: str, req: dict[str, Any], timeout: float = 30.0, progress_key: str | None = None,
             progress: Progress | None = None) -> dict[str, Any]:
        """Query ``key`` and return the reply (``progress`` fed from ``progress_key`` meanwhile);
        NoService when nothing answers, ServiceError for an error reply."""
        from reach.services.common.zenoh_io import NoReply, call
        if self.session is None:
            raise ReachError("the client is closed", code="closed")
        sub = None
        if progress is not None and progress_key is not None:
            def on(sample: Any) -> None:
                m = codec.decode_raw(sample.payload.to_bytes())
                progress(m.get("done"), m.get("total"), m.get("stage"))
            sub = self.session.declare_subscriber(progress_key, on)
        try:
            return call(self.session, key, req, timeout=timeout)
        except NoReply:
            who = key.split("/")[1]
            raise NoService(f"no {who} answers: start the services with `reach up`") from None
        except codec.RemoteError as e:
            if e.code == "busy":
                raise Busy(e.message, e.retry_after_s) from None
            raise ServiceError(e.message, code=e.code, field=e.field) from None
        finally:
            if sub is not None:
                sub.undeclare()

    def plan(self, target: Sequence[float], start: Sequence[float] | None = None, params: dict | None = None,
             execute: bool = False, scene: dict | None = None) -> dict[str, Any]:
        """Plan a reach to ``target`` (see :func:`plan_request`); the planner's reply: reached, reason,
        steps, neurons (L,), commands (T, 10), predicted_hand (T, 3), ... and, executed, final_hand
        (3,) and distance_m."""
        return self.call(keys.PLANNER_PLAN, plan_request(target, start, params, execute, scene), TIMEOUTS["plan"])

    def babble(self, kind: str = "train", episodes: int | None = None, starts: int = 1, seed: int | None = None,
               progress: Progress | None = None, strategy: str | None = None,
               chain_length: int | None = None) -> dict[str, Any]:
        """Babble a dataset (see :func:`babble_request`); {dataset, episodes, new, seconds, eps_per_s,
        retried, max_arc_error_m}."""
        req = babble_request(self.cfg, kind, episodes, starts, seed, strategy, chain_length)
        return self.call(keys.BABBLER_RUN, req, TIMEOUTS["babble"], keys.BABBLER_PROGRESS, progress)

    def learn(self, dataset: str | None = None, *, latent_dim: int | None = None, phi: int | None = None,
              resolution_factor: float | None = None, variant: str | None = None, set: list[str] | None = None,
              progress: Progress | None = None) -> dict[str, Any]:
        """The three passes on a dataset (see :func:`learn_request`); {version, metrics}."""
        req = learn_request(self.cfg, dataset, latent_dim=latent_dim, phi=phi, resolution_factor=resolution_factor,
                            variant=variant, set=set)
        return self.call(keys.LEARNER_TRAIN, req, TIMEOUTS["learn"], keys.LEARNER_PROGRESS, progress)

    def experiment(self, names: Sequence[str], quick: bool = False, out: str | None = None,
                   progress: Progress | None = None, seeds: Sequence[int] | None = None,
                   sizes: dict[str, int] | None = None) -> dict[str, Any]:
        """Run experiments on the evaluator (see :func:`experiment_request`); {out, seconds, table}."""
        return self.call(keys.EVALUATOR_RUN, experiment_request(names, quick, out, seeds, sizes), TIMEOUTS["experiment"],
                         keys.EVALUATOR_PROGRESS, progress)

    def fk(self, q: Sequence[float], sim: int = 0) -> dict[str, Any]:
        """Forward kinematics on sim ``sim``: joints (5,) rad -> {hand (1, 3) m, ...}."""
        return self.call(keys.sim(sim, "fk"), {"q": np.asarray(q, np.float64)}, TIMEOUTS["sim"])

    def execute(self, cmd: np.ndarray, start: Sequence[float] | None = None, sim: int = 0) -> dict[str, Any]:
        """Execute commands (T, 10) (joint positions and velocities at task.dt) on sim ``sim`` from
        ``start`` (5,) rad; {samples, hand, final_hand, wall_s, ...}."""
        req: dict[str, Any] = {"cmd": np.asarray(cmd, np.float64)}
        if start is not None:
            req["start"] = np.asarray(start, np.float64)
        return self.call(keys.sim(sim, "execute"), req, TIMEOUTS["sim"])

    # -- live reaching (the reacher service and the sims' streams) --------------------------------
    def goal(self, target: Sequence[float] | None, sim: int = 0, corrections: int | None = None,
             params: dict | None = None) -> dict[str, Any]:
        """Start a live reach to ``target`` (3,) m (chest frame) on sim ``sim``, or change the goal
        of the running one; ``None`` removes the goal (the arm stops). {accepted, reach}."""
        if target is None:
            return self.call(keys.REACHER_GOAL, {"stop": True}, TIMEOUTS["sim"])
        req: dict[str, Any] = {"target": _checked(codec.Array((3,)), target, "target"), "sim": int(sim)}
        if corrections is not None:
            req["corrections"] = int(corrections)
        if params:
            req["params"] = params
        return self.call(keys.REACHER_GOAL, req, TIMEOUTS["sim"])

    def reach(self, target: Sequence[float], sim: int = 0, corrections: int | None = None,
              on_status: Callable[[dict[str, Any]], None] | None = None, timeout: float = 120.0) -> dict[str, Any]:
        """A live closed-loop reach to ``target``, waited for: the reacher's final status {phase:
        arrived|stopped|failed, distance_m (what the robot sees), submovements, ...};
        ``on_status`` sees every status on the way."""
        import threading
        done = threading.Event()
        box: dict[str, Any] = {}
        mine: dict[str, int] = {}

        def on(sample: Any) -> None:
            st = codec.decode_raw(sample.payload.to_bytes())
            if st.get("reach") != mine.get("reach"):  # another reach's, or before the goal's reply
                return
            if on_status is not None:
                on_status(st)
            if st.get("phase") in ("arrived", "stopped", "failed"):
                box["end"] = st
                done.set()

        sub = self.session.declare_subscriber(keys.REACHER_STATUS, on)
        try:
            mine["reach"] = int(self.goal(target, sim, corrections)["reach"])
            if not done.wait(timeout):
                raise ReachError(f"the reach did not end within {timeout} s", code="timeout")
            return box["end"]
        finally:
            sub.undeclare()

    def push(self, dq: Sequence[float] | None = None, sim: int = 0, force: Sequence[float] | None = None,
             duration_s: float = 0.5) -> dict[str, Any]:
        """Push the arm of sim ``sim``: add the joint-velocity impulse dq (5,) rad/s now, or push
        its hand with ``force`` (3,) N (chest frame) for ``duration_s`` s. {pushes}."""
        if (dq is None) == (force is None):
            raise BadRequest("give dq or force, not both or neither", field="dq")
        if dq is not None:
            req: dict[str, Any] = {"dq": _checked(codec.Array((5,)), dq, "dq")}
        else:
            req = {"force": _checked(codec.Array((3,)), force, "force"), "duration_s": float(duration_s)}
        return self.call(keys.sim(sim, "push"), req, TIMEOUTS["sim"])
