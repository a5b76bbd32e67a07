"""Zenoh plumbing shared by the services: sessions, a queryable service loop, client calls.

Pitfalls handled here (../shared/STACK-NOTES.md): no multicast (clients connect to one router on
loopback), answer every query inside ``with query:``, never block in a Zenoh callback (queries go
to a worker thread), close the session on SIGTERM so the interpreter can exit.
"""

from __future__ import annotations

import json
import logging
import queue
import signal
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import zenoh

from reach.shared.wire import codec, keys
from reach.shared.config import Config
from reach.shared.errors import ReachError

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


@dataclass
class Handler:
    key: str
    schema: codec.Schema
    fn: Callable[[dict[str, Any]], dict[str, Any]]


class Service:
    """A service process: a liveliness token, queryables served on one worker thread, publishers.

    Handlers get the decoded, schema-checked request and return the reply map. A ReachError
    becomes an error reply with its code and field; any other exception becomes ``internal``
    with its message and a log line. The service keeps going.
    """

    def __init__(self, cfg: Config, name: str, instance: str | int = "0"):
        self.cfg, self.name, self.instance = cfg, name, str(instance)
        self.log = logging.getLogger(f"reach.{name}.{instance}")
        self.handlers: list[Handler] = []
        self.session: zenoh.Session | None = None
        self.stop = threading.Event()
        self._queue: queue.Queue = queue.Queue()
        self._pubs: dict[str, Any] = {}
        self._entities: list[Any] = []
        self._background: list[Callable[[], None]] = []
        self._subs: list[tuple[str, Callable[[dict[str, Any]], None]]] = []

    def handle(self, key: str, schema: codec.Schema, fn: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
        self.handlers.append(Handler(key, schema, fn))

    def background(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on its own thread once the session is open (it should watch self.stop)."""
        self._background.append(fn)

    def subscribe(self, key: str, fn: Callable[[dict[str, Any]], None]) -> None:
        """Decode messages on ``key`` and pass them to ``fn`` on the worker thread."""
        self._subs.append((key, fn))

    def publish(self, key: str, msg: dict[str, Any], reliable: bool = True) -> None:
        """Publish ``msg``; reliable data blocks under congestion, telemetry may be dropped."""
        if self.session is None:
            return
        pub = self._pubs.get(key)
        if pub is None:
            cc = zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP
            pub = self._pubs[key] = self.session.declare_publisher(key, congestion_control=cc)
        pub.put(codec.encode(msg))

    # -- the loop ------------------------------------------------------------------------

    def _serve_one(self, item: Any) -> None:
        kind, obj, h = item
        if kind == "sub":
            try:
                h(codec.decode_raw(obj))
            except Exception:
                self.log.exception("subscriber on failed")
            return
        query = obj
        with query:
            try:
                payload = query.payload.to_bytes() if query.payload is not None else codec.encode({})
                req = codec.decode(payload, h.schema)
                reply = h.fn(req)
                query.reply(query.key_expr, codec.encode(reply))
            except ReachError as e:
                self.log.warning("rejected request on %s: [%s] %s", h.key, e.code, e)
                query.reply_err(codec.encode_error(e.code, str(e), e.field))
            except Exception as e:  # keep serving whatever happens
                self.log.error("internal error on %s: %s\n%s", h.key, e, traceback.format_exc())
                query.reply_err(codec.encode_error("internal", f"{type(e).__name__}: {e}"))

    def _worker(self) -> None:
        while not self.stop.is_set():
            try:
                item = self._queue.get(timeout=0.2)
            except queue.Empty:
                continue
            self._serve_one(item)

    def run(self) -> None:
        """Open the session, declare everything, serve until SIGTERM/SIGINT, then close."""
        signal.signal(signal.SIGTERM, lambda *_: self.stop.set())
        signal.signal(signal.SIGINT, lambda *_: self.stop.set())
        self.session = open_session(self.cfg)
        try:
            for h in self.handlers:
                self._entities.append(self.session.declare_queryable(
                    h.key, lambda q, h=h: self._queue.put(("query", q, h))))
            for key, fn in self._subs:
                self._entities.append(self.session.declare_subscriber(
                    key, lambda s, fn=fn: self._queue.put(("sub", s.payload.to_bytes(), fn))))
            token = self.session.liveliness().declare_token(keys.alive(self.name, self.instance))
            self._entities.append(token)
            threads = [threading.Thread(target=self._worker, daemon=True, name=f"{self.name}-worker")]
            threads += [threading.Thread(target=fn, daemon=True) for fn in self._background]
            for t in threads:
                t.start()
            self.log.info("%s/%s serving %s", self.name, self.instance, [h.key for h in self.handlers])
            while not self.stop.is_set():
                self.stop.wait(0.5)
            self.log.info("%s/%s stopping", self.name, self.instance)
            for t in threads:
                t.join(timeout=5.0)
        finally:
            for e in reversed(self._entities):
                try:
                    e.undeclare()
                except Exception:
                    pass
            for p in self._pubs.values():
                try:
                    p.undeclare()
                except Exception:
                    pass
            self.session.close()


def setup_logging(name: str, level: int = logging.INFO) -> None:
    """Log to stderr, which supervisord keeps in var/logs/<program>.log."""
    logging.basicConfig(level=level, format=f"%(asctime)s %(levelname)s [{name}] %(name)s: %(message)s")
