"""A service declares itself: its name, its queryables ``{key: (schema, method)}``, what it
publishes and subscribes to, and its lifecycle hooks ``start()`` / ``close()``.

A service never builds Zenoh things itself: it gets a :class:`Port` (publish, call, alive,
session; ``zenoh_io.ZenohPort`` in a process, a fake in unit tests) and keeps its state on the
instance. Handler methods take the decoded, schema-checked request map and return the reply map,
so a test can call them directly. :func:`answer` is the one place that turns a request payload
into a reply: a ReachError becomes an error reply with its code and field, anything else
``internal`` with a log line.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from typing import Any, Callable, ClassVar, Protocol

from reach.shared import config
from reach.shared.errors import ReachError
from reach.shared.wire import codec

Handler = Callable[[dict[str, Any]], dict[str, Any]]

_request = threading.local()  # the request a worker thread is answering (request_timing)


def request_timing() -> dict[str, float]:
    """What the request being answered on this thread has cost before its handler ran, ms:
    ``queued`` (from the Zenoh callback to a worker taking it; absent when called directly) and
    ``request_decode`` (msgpack and the schema check). {} outside :func:`answer`. A handler adds
    it to its reply's timing so that a client can tell the service's share of a round trip from
    the transport's (benchmarks/bench_plan_service.py)."""
    return dict(getattr(_request, "timing", {}))


class Port(Protocol):
    """The Zenoh side of a service process."""

    session: Any  # the zenoh.Session, for code that talks Zenoh itself (the evaluator's backend)

    def publish(self, key: str, msg: dict[str, Any], reliable: bool = True) -> None:
        """Publish ``msg``; reliable data blocks under congestion, telemetry may be dropped."""

    def call(self, key: str, msg: dict[str, Any] | None = None, timeout: float = 30.0) -> dict[str, Any]:
        """Query ``key``; the first reply decoded; RemoteError for an error reply, NoReply for none."""

    def alive(self, timeout: float = 1.0) -> list[tuple[str, str]]:
        """(service, instance) of every live liveliness token."""


class Service:
    """The base of every service class. Subclasses set ``name`` and ``description`` and override
    the declarations they need; the declarations are class methods of the instance id, so the
    registry can document keys without building a service.

    ``per_sim``: one process per sim id (``--id N``, keys under reach/sim/<N>/).
    ``torch_threads``: set before the service is built (1 on a small machine; None: leave it).
    ``workers``: threads that serve its queries (services/common/zenoh_io.py): 1 unless every
    handler is safe to run concurrently (a service owning one MuJoCo sim is not).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    per_sim: ClassVar[bool] = False
    torch_threads: ClassVar[int | None] = None
    workers: ClassVar[int] = 1

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        self.cfg, self.port, self.instance = cfg, port, str(instance)
        self.log = logging.getLogger(f"reach.{self.name}.{self.instance}")

    # -- declarations ----------------------------------------------------------------------

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        """key -> (request schema, name of the handler method)."""
        return {}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        """key -> a summary of the messages published on it."""
        return {}

    @classmethod
    def subscribes(cls, instance: str) -> dict[str, str]:
        """key -> name of the method that takes each decoded message."""
        return {}

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> None:
        """Called once the port is open, before the first request."""

    def close(self) -> None:
        """Called after the last request, once the port is closed (flush, release)."""

    # -- bound declarations ----------------------------------------------------------------

    def handlers(self) -> dict[str, tuple[codec.Schema, Handler]]:
        """key -> (schema, bound handler method) of this instance."""
        return {k: (schema, getattr(self, m)) for k, (schema, m) in self.queryables(self.instance).items()}

    def subscribers(self) -> dict[str, Callable[[dict[str, Any]], None]]:
        """key -> bound method of this instance."""
        return {k: getattr(self, m) for k, m in self.subscribes(self.instance).items()}


def answer(log: logging.Logger, key: str, schema: codec.Schema, fn: Handler,
           payload: bytes | None, queued_s: float | None = None) -> tuple[bool, bytes]:
    """(ok, encoded reply) for one request ``payload`` (None: an empty request) on ``key``.

    ok is False for an error reply ``{"error": {code, message, field}}``: the ReachError's code and
    field (bad_request, no_model, unreachable, no_sim, ...), or ``internal`` for any other
    exception, which is logged with its traceback: a bug, not the caller's fault.
    queued_s: how long the request waited for a worker (s), for :func:`request_timing`.
    """
    t0 = time.perf_counter()
    try:
        req = codec.decode(payload if payload is not None else codec.encode({}), schema)
        _request.timing = dict(request_decode=1e3 * (time.perf_counter() - t0))
        if queued_s is not None:
            _request.timing["queued"] = 1e3 * queued_s
        return True, codec.encode(fn(req))
    except ReachError as e:
        log.warning("rejected request on %s: [%s] %s", key, e.code, e)
        return False, codec.encode_error(e.code, str(e), e.field)
    except Exception as e:  # keep serving whatever happens
        log.error("internal error on %s: %s\n%s", key, e, traceback.format_exc())
        return False, codec.encode_error("internal", f"{type(e).__name__}: {e}")
    finally:
        _request.timing = {}
