"""Zenoh plumbing shared by the services: sessions, client calls, a service's port and its loop.

Pitfalls handled here: no multicast (clients connect to one router on loopback), answer every
query inside ``with query:``, never block in a Zenoh callback (queries go to a worker thread),
close the session on SIGTERM so the interpreter can exit.
"""

from __future__ import annotations

import json
import logging
import queue
import signal
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from reach.services.common.service import Service, answer
from reach.shared.wire import codec, keys
from reach.shared.config import Config

log = logging.getLogger("reach.zenoh")

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def zenoh_config(cfg: Config, mode: str = "client", file: str | Path | None = None) -> zenoh.Config:
    """The Zenoh configuration for ``mode`` (client | router | peer), from deploy/*.json5.

    The router endpoint comes from ``cfg.zenoh.router`` so that tests can run on their own port.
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
    return conf


def open_session(cfg: Config, mode: str = "client", connect_timeout_ms: int | None = None) -> zenoh.Session:
    """Open a session; ``connect_timeout_ms`` overrides the config's (-1 waits for the router)."""
    zenoh.try_init_log_from_env()
    conf = zenoh_config(cfg, mode)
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

    def publish(self, key: str, msg: dict[str, Any], reliable: bool = True) -> None:
        """Publish ``msg``; reliable data blocks under congestion, telemetry may be dropped."""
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
    """Queryables and subscribers of one service, served on one worker thread."""

    def __init__(self, svc: Service, session: zenoh.Session, stop: threading.Event) -> None:
        self.svc, self.session, self.stop = svc, session, stop
        self.queue: queue.Queue = queue.Queue()
        self.entities: list[Any] = []

    def declare(self) -> None:
        for key, (schema, fn) in self.svc.handlers().items():
            self.entities.append(self.session.declare_queryable(
                key, lambda q, h=(key, schema, fn): self.queue.put(("query", q, h))))
        for key, fn in self.svc.subscribers().items():
            self.entities.append(self.session.declare_subscriber(
                key, lambda s, fn=fn: self.queue.put(("sub", s.payload.to_bytes(), fn))))
        self.entities.append(self.session.liveliness().declare_token(keys.alive(self.svc.name, self.svc.instance)))

    def serve_one(self, item: Any) -> None:
        kind, obj, h = item
        if kind == "sub":
            try:
                h(codec.decode_raw(obj))
            except Exception:
                self.svc.log.exception("subscriber on failed")
            return
        key, schema, fn = h
        query = obj
        with query:
            ok, reply = answer(self.svc.log, key, schema, fn,
                               query.payload.to_bytes() if query.payload is not None else None)
            if ok:
                query.reply(query.key_expr, reply)
            else:
                query.reply_err(reply)

    def worker(self) -> None:
        while not self.stop.is_set():
            try:
                item = self.queue.get(timeout=0.2)
            except queue.Empty:
                continue
            self.serve_one(item)

    def undeclare(self) -> None:
        for e in reversed(self.entities):
            try:
                e.undeclare()
            except Exception:
                pass


def serve(cls: type[Service], cfg: Config, instance: str | int = "0") -> None:
    """Run one service process: open the session, build ``cls`` on its port, ``start()``, declare
    its queryables, subscribers and liveliness token, serve until SIGTERM/SIGINT, then undeclare,
    close the session and ``close()`` the service."""
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    session = open_session(cfg)
    port = ZenohPort(session)
    svc: Service | None = None
    loop: _Loop | None = None
    try:
        svc = cls(cfg, port, instance)
        svc.start()
        loop = _Loop(svc, session, stop)
        loop.declare()
        worker = threading.Thread(target=loop.worker, daemon=True, name=f"{svc.name}-worker")
        worker.start()
        svc.log.info("%s/%s serving %s", svc.name, svc.instance, list(svc.handlers()))
        while not stop.is_set():
            stop.wait(0.5)
        svc.log.info("%s/%s stopping", svc.name, svc.instance)
        worker.join(timeout=5.0)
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
