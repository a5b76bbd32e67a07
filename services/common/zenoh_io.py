"""Zenoh plumbing shared by the services: sessions, client calls, a service's port and its loop.

Pitfalls handled here: no multicast (clients connect to one router on loopback), answer every
query inside ``with query:``, never block in a Zenoh callback (queries go to a worker thread),
close the session on SIGTERM so the interpreter can exit.
"""

from __future__ import annotations

import json
import logging
import signal
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import zenoh

from reach.services.common.service import Service, answer
from reach.shared.wire import codec, keys
from reach.shared.config import Config, ZenohConf

log = logging.getLogger("reach.zenoh")

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def zenoh_config(cfg: Config, mode: str = "client", file: str | Path | None = None,
                 user: str = "client") -> zenoh.Config:
    """The Zenoh configuration for ``mode`` (client | router | peer), from deploy/*.json5.

    The router endpoint comes from ``cfg.zenoh.router`` so that tests can run on their own port.
    With ``zenoh.secure_dir`` set: TLS, ``user``'s password, and on the router the users and the
    access rules (services/common/secure.py).
    """
    path = Path(file) if file else DEPLOY / ("zenoh-router.json5" if mode == "router" else "zenoh-client.json5")
    conf = zenoh.Config.from_file(str(path))
    ep = json.dumps([cfg.zenoh.router])
    if file is None:
        if mode == "router":
            conf.insert_json5("listen/endpoints", ep)
        else:
            conf.insert_json5("mode", json.dumps(mode))
            conf.insert_json5("connect/endpoints", ep)
            conf.insert_json5("connect/timeout_ms", str(cfg.zenoh.connect_timeout_ms))
    conf.insert_json5("transport/link/tx/lease", str(cfg.zenoh.lease_ms))
    if cfg.zenoh.secure_dir:
        from reach.services.common import secure
        secure.apply(conf, cfg.zenoh.secure_dir, mode, user)
    return conf


def open_session(cfg: Config, mode: str = "client", connect_timeout_ms: int | None = None,
                 user: str = "client") -> zenoh.Session:
    """Open a session; ``connect_timeout_ms`` overrides the config's (-1 waits for the router);
    ``user``: who it connects as in a secured deployment (a service's name, or client)."""
    zenoh.try_init_log_from_env()
    conf = zenoh_config(cfg, mode, user=user)
    if connect_timeout_ms is not None:
        conf.insert_json5("connect/timeout_ms", str(connect_timeout_ms))
    return zenoh.open(conf)


class NoReply(RuntimeError):
    """No service answered (none is up on that key, or it timed out)."""


def call(session: zenoh.Session, key: str, msg: dict[str, Any] | None = None, timeout: float = 30.0) -> dict[str, Any]:
    """Query ``key`` with ``msg``; return the first reply decoded, raise RemoteError/NoReply."""
    replies = session.get(key, payload=codec.encode(msg or {}), timeout=timeout)
    for r in replies:
        if r.ok is not None:
            return codec.check_reply(codec.decode_raw(r.ok.payload.to_bytes()))
        payload = r.err.payload.to_bytes()
        try:
            codec.check_reply(codec.decode_raw(payload))
        except codec.RemoteError:
            raise
        except codec.MessageError:
            pass
        raise codec.RemoteError("transport", payload.decode("utf-8", "replace"))
    raise NoReply(f"no service answered on {key}")


def alive(session: zenoh.Session, timeout: float = 1.0) -> list[tuple[str, str]]:
    """(service, instance) of every live token under reach/alive/**."""
    out = []
    for r in session.liveliness().get(keys.ALIVE_ALL, timeout=timeout):
        if r.ok is not None:
            out.append(keys.parse_alive(str(r.ok.key_expr)))
    return sorted(set(out))


def wait_alive(session: zenoh.Session, wanted: list[tuple[str, str]], timeout: float = 30.0) -> list[tuple[str, str]]:
    """Wait until every (service, instance) in ``wanted`` holds a liveliness token."""
    deadline = time.monotonic() + timeout
    while True:
        up = alive(session, timeout=0.5)
        missing = [w for w in wanted if w not in up]
        if not missing:
            return up
        if time.monotonic() > deadline:
            raise TimeoutError(f"not up after {timeout:.0f} s: {missing}")
        time.sleep(0.1)


class ZenohPort:
    """A service's Zenoh side (``service.Port``): publishers made on first use, calls, liveliness."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self._pubs: dict[str, Any] = {}
        self._lock = threading.Lock()  # a service with several workers publishes from each

    def publish(self, key: str, msg: dict[str, Any], reliable: bool = True) -> None:
        """Publish ``msg``; reliable data blocks under congestion, telemetry may be dropped."""
        with self._lock:
            pub = self._pubs.get(key)
            if pub is None:
                cc = zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP
                pub = self._pubs[key] = self.session.declare_publisher(key, congestion_control=cc)
        pub.put(codec.encode(msg))

    def call(self, key: str, msg: dict[str, Any] | None = None, timeout: float = 30.0) -> dict[str, Any]:
        return call(self.session, key, msg, timeout=timeout)

    def alive(self, timeout: float = 1.0) -> list[tuple[str, str]]:
        return alive(self.session, timeout=timeout)

    def close(self) -> None:
        for p in self._pubs.values():
            try:
                p.undeclare()
            except Exception:
                pass
        self._pubs.clear()


class _Loop:
    """Queryables and subscribers of one service, served on ``svc.workers`` worker threads.

    Queries wait in a queue of at most ``zenoh.queue_max``: one past it is answered at once with
    code ``busy`` and ``retry_after_s`` (``zenoh.busy_retry_s``), so a flood costs no memory beyond
    the bound and a caller learns at once that it should come back. A payload over
    ``zenoh.max_request_bytes`` is refused in the Zenoh callback, before it is copied or decoded.
    Subscriber messages are never answered busy: they have their own queue
    (``zenoh.sub_queue_max``), which drops the oldest message past it (logged), and are served in
    order, one at a time; with queries waiting too, messages and queries take turns (a stream at
    the control rate, a sim's commands or its state, must not starve a goal or a push). With one worker everything a service does runs on that
    one thread, which a service owning one MuJoCo sim relies on.
    """

    def __init__(self, svc: Service, session: zenoh.Session, stop: threading.Event, zc: ZenohConf) -> None:
        self.svc, self.session, self.stop = svc, session, stop
        self.queue_max, self.retry_s, self.max_bytes = zc.queue_max, zc.busy_retry_s, zc.max_request_bytes
        self.cond = threading.Condition()
        self.queries: deque = deque()
        self.subs: deque = deque(maxlen=zc.sub_queue_max)
        self.sub_active = False  # a worker is serving a subscriber message (they go one at a time)
        self.query_turn = False  # a message was just handed out: a waiting query goes next
        self.busy = self.dropped = 0  # counts, for the log
        self.entities: list[Any] = []

    def declare(self) -> None:
        for key, (schema, fn) in self.svc.handlers().items():
            self.entities.append(self.session.declare_queryable(
                key, lambda q, h=(key, schema, fn): self.on_query(q, h)))
        for key, fn in self.svc.subscribers().items():
            self.entities.append(self.session.declare_subscriber(
                key, lambda s, fn=fn: self.on_sample(s.payload.to_bytes(), fn)))
        self.entities.append(self.session.liveliness().declare_token(keys.alive(self.svc.name, self.svc.instance)))

    # -- Zenoh callbacks: never block, never decode --------------------------------------------

    def on_query(self, query: zenoh.Query, h: tuple) -> None:
        size = len(query.payload) if query.payload is not None else 0
        try:
            codec.check_size(size, self.max_bytes)
        except codec.MessageError as e:
            self.svc.log.warning("rejected request on %s: %s", h[0], e)
            self._refuse(query, codec.encode_error(e.code, str(e), e.field))
            return
        with self.cond:
            if len(self.queries) < self.queue_max:
                self.queries.append((query, h, time.perf_counter()))
                self.cond.notify()
                return
            self.busy += 1
            n = self.busy
        if n == 1 or n % 1000 == 0:
            self.svc.log.warning("busy: %d queries waiting, %d answered busy so far", self.queue_max, n)
        self._refuse(query, codec.encode_error(
            "busy", f"{self.svc.name} is busy: {self.queue_max} requests already waiting (zenoh.queue_max); "
                    f"retry in {self.retry_s:g} s", "", retry_after_s=self.retry_s))

    def on_sample(self, payload: bytes, fn: Any) -> None:
        with self.cond:
            if len(self.subs) == self.subs.maxlen:
                self.dropped += 1
                if self.dropped == 1 or self.dropped % 1000 == 0:
                    self.svc.log.warning("subscriber queue full (zenoh.sub_queue_max = %d): %d oldest dropped",
                                         self.subs.maxlen, self.dropped)
            self.subs.append((payload, fn))
            self.cond.notify()

    @staticmethod
    def _refuse(query: zenoh.Query, reply: bytes) -> None:
        with query:
            query.reply_err(reply)

    # -- workers -------------------------------------------------------------------------------

    def serve_query(self, query: zenoh.Query, h: tuple, arrived: float | None = None) -> None:
        """Answer one query (``arrived``: perf_counter when the Zenoh callback queued it)."""
        key, schema, fn = h
        queued = None if arrived is None else time.perf_counter() - arrived
        with query:
            ok, reply = answer(self.svc.log, key, schema, fn,
                               query.payload.to_bytes() if query.payload is not None else None, queued)
            if ok:
                query.reply(query.key_expr, reply)
            else:
                query.reply_err(reply)

    def next_item(self) -> tuple[str, Any] | None:
        """The next subscriber message (unless another worker serves one) or query; None on stop."""
        with self.cond:
            while not self.stop.is_set():
                if self.queries and (self.query_turn or not self.subs or self.sub_active):
                    self.query_turn = False
                    return "query", self.queries.popleft()
                if self.subs and not self.sub_active:
                    self.sub_active, self.query_turn = True, True
                    return "sub", self.subs.popleft()
                self.cond.wait(0.2)
        return None

    def worker(self) -> None:
        while (item := self.next_item()) is not None:
            kind, obj = item
            if kind == "query":
                self.serve_query(*obj)
                continue
            payload, fn = obj
            try:
                fn(codec.decode_raw(payload))
            except Exception:
                self.svc.log.exception("subscriber failed")
            finally:
                with self.cond:
                    self.sub_active = False
                    self.cond.notify()

    def undeclare(self) -> None:
        for e in reversed(self.entities):
            try:
                e.undeclare()
            except Exception:
                pass
        with self.cond:  # queries still waiting get an answer, not a timeout
            left, self.queries = list(self.queries), deque()
        for query, *_ in left:
            try:
                self._refuse(query, codec.encode_error("unavailable", f"{self.svc.name} is stopping"))
            except Exception:
                pass


def serve(cls: type[Service], cfg: Config, instance: str | int = "0") -> None:
    """Run one service process: open the session, build ``cls`` on its port, ``start()``, declare
    its queryables, subscribers and liveliness token, serve on ``cls.workers`` threads until
    SIGTERM/SIGINT, then undeclare, close the session and ``close()`` the service."""
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    session = open_session(cfg, user=cls.name)
    port = ZenohPort(session)
    svc: Service | None = None
    loop: _Loop | None = None
    try:
        svc = cls(cfg, port, instance)
        svc.start()
        loop = _Loop(svc, session, stop, cfg.zenoh)
        loop.declare()
        workers = [threading.Thread(target=loop.worker, daemon=True, name=f"{svc.name}-worker-{i}")
                   for i in range(max(1, svc.workers))]
        for w in workers:
            w.start()
        svc.log.info("%s/%s serving %s on %d worker(s)", svc.name, svc.instance, list(svc.handlers()), len(workers))
        while not stop.is_set():
            stop.wait(0.5)
        svc.log.info("%s/%s stopping", svc.name, svc.instance)
        for w in workers:
            w.join(timeout=5.0)
    finally:
        if loop is not None:
            loop.undeclare()
        port.close()
        session.close()
        if svc is not None:
            svc.close()


def setup_logging(name: str, level: int = logging.INFO) -> None:
    """Log to stderr, which supervisord keeps in var/logs/<program>.log."""
    logging.basicConfig(level=level, format=f"%(asctime)s %(levelname)s [{name}] %(name)s: %(message)s")
