"""One root for every error a user can cause: ``ReachError`` carries a ``code`` (the wire error
code of an error reply) and the ``field`` of the request or configuration it names.

The service layer replies ``{"error": {"code", "message", "field"}}`` for a ReachError and
``internal`` (with a log line) for anything else; the CLI prints ``reach: <message>`` and exits.
Subclasses fix the code; raise them, never a bare ReachError, where one fits.
"""

from __future__ import annotations


class ReachError(Exception):
    """An error a user can cause and fix: bad input, no model, an unreachable target."""

    code: str = "bad_request"

    def __init__(self, message: str, *, field: str = "", code: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        if code is not None:
            self.code = code


class BadRequest(ReachError, ValueError):
    """A request, a command or a configuration value that does not fit its schema."""

    code = "bad_request"


class NotFound(ReachError, LookupError):
    """Something the request needs is not there (a model, a dataset, a sim)."""

    code = "not_found"


class Unreachable(BadRequest):
    """A target the learned map does not cover: no learned hand position lies near it.

    The root of planning's ``goals.Unreachable``; the oracle's IK failure
    (``oracle.Unreachable``, code ``ik_unreachable``) is a different thing: the arm itself
    cannot get there.
    """

    code = "unreachable"


class StorageFull(ReachError, OSError):
    """The disk (or the quota) is full: a write could not finish. The write was atomic, so
    nothing stored before it changed; free space and ask again."""

    code = "disk_full"
