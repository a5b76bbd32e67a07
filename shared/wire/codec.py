"""The message codec: msgpack maps with a schema version, numpy arrays as dtype + shape + bytes.

Wire format (any msgpack library can read and write it):
- every message is a map with ``"v": SCHEMA_VERSION``;
- a numpy array is the map ``{"nd": 1, "dtype": "<f8", "shape": [T, 3], "data": <bin>}``
  (little-endian dtype string, C order); requests may instead give plain arrays of numbers;
- an error reply (sent with Zenoh's ``reply_err``) is ``{"v": 1, "error": {"code", "message",
  "field"}}``.

Decoding is strict: :func:`decode` checks the message against a :class:`Schema` and raises
:class:`MessageError` naming the offending field (wrong type or shape, NaN/inf, missing or
unknown field).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import msgpack
import numpy as np

from reach.shared import config
from reach.shared.errors import BadRequest

SCHEMA_VERSION = 1


class MessageError(BadRequest):
    """A message that does not fit its schema. ``code`` is machine-readable, ``field`` a path."""

    def __init__(self, field: str, message: str, code: str = "bad_request"):
        super().__init__(message, field=field, code=code)

    def __str__(self) -> str:
        return f"{self.field}: {self.message}" if self.field else self.message


# --- arrays -----------------------------------------------------------------------------

def _pack_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        if a.dtype.kind not in "biuf":
            raise TypeError(f"cannot encode array of dtype {a.dtype}")
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        return {"nd": 1, "dtype": a.dtype.str, "shape": list(a.shape), "data": a.tobytes()}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _is_nd(m: Any) -> bool:
    return isinstance(m, dict) and m.get("nd") == 1 and "data" in m and "dtype" in m


def _unpack_nd(m: dict, where: str = "") -> np.ndarray:
    try:
        dt = np.dtype(m["dtype"])
        shape = tuple(int(s) for s in m["shape"])
        if dt.kind not in "biuf":
            raise ValueError(f"dtype {dt} not allowed")
        # copy: np.frombuffer views are read-only and tied to the payload
        return np.frombuffer(m["data"], dtype=dt).reshape(shape).copy()
    except Exception as e:  # noqa: BLE001 - numpy raises many kinds (OverflowError for an inf size, ...)
        raise MessageError(where, f"malformed array ({short(e, 200)})") from None


def _object_hook(m: dict) -> Any:
    # a malformed array stays a map: the schema's Array field then refuses it naming its field
    if _is_nd(m):
        try:
            return _unpack_nd(m)
        except MessageError:
            return m
    return m


def encode(msg: dict[str, Any]) -> bytes:
    """Encode a message map (numpy arrays inside become nd maps); adds the schema version."""
    body = {"v": SCHEMA_VERSION, **msg}
    return msgpack.packb(body, default=_pack_default, use_bin_type=True)


def decode_raw(payload: bytes) -> dict[str, Any]:
    """Unpack without a schema (arrays become numpy); checks only the envelope."""
    try:
        msg = msgpack.unpackb(payload, object_hook=_object_hook, raw=False, strict_map_key=True)
    except MessageError:
        raise
    except Exception as e:  # msgpack raises several types
        raise MessageError("payload", f"not a msgpack message ({type(e).__name__}: {e})") from None
    if not isinstance(msg, dict):
        raise MessageError("payload", f"a message must be a map, got {type(msg).__name__}")
    if "v" not in msg:
        raise MessageError("v", "missing schema version")
    if type(msg["v"]) is not int or msg["v"] != SCHEMA_VERSION:  # true and 1.0 equal 1 in Python
        raise MessageError("v", f"schema version {msg['v']!r} not supported (this end speaks {SCHEMA_VERSION})",
                           code="version")
    return msg


def encode_error(code: str, message: str, field: str = "", **extra: Any) -> bytes:
    """An error reply; ``extra`` adds fields to the error map (``busy``: ``retry_after_s``).
    The message and field are cut to MAX_MESSAGE / MAX_FIELD characters: a request's huge
    string quoted back must not make a huge reply."""
    return encode({"error": {"code": code, "message": short(message, MAX_MESSAGE), "field": short(field, MAX_FIELD),
                             **extra}})


MAX_MESSAGE, MAX_FIELD = 2000, 200  # characters of an error reply's message and field


def short(text: str, limit: int = 80) -> str:
    """``text`` cut to ``limit`` characters (an ellipsis and the full length say it was cut)."""
    text = str(text)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def check_size(n: int, limit: int) -> None:
    """Refuse a payload of ``n`` bytes over ``limit`` bytes before anything decodes it (field
    ``payload``), so an oversized request costs no more memory than its bytes."""
    if n > limit:
        raise MessageError("payload", f"request of {n} bytes is over the limit of {limit} bytes "
                                      f"(zenoh.max_request_bytes)")


# --- schemas ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Array:
    """A numeric array field. ``shape`` entries: an int, or None for any size."""

    shape: tuple[int | None, ...]
    kind: str = "f"  # f: float (ints accepted and converted), i: integer
    finite: bool = True

    def check(self, value: Any, where: str) -> np.ndarray:
        if _is_nd(value):
            value = _unpack_nd(value, where)
        if isinstance(value, (list, tuple)):
            try:
                value = np.array(value, dtype=np.float64 if self.kind == "f" else np.int64)
            except (ValueError, TypeError):
                raise MessageError(where, "expected an array of numbers (ragged or non-numeric list)") from None
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and self.shape == ():
            value = np.array(value, dtype=np.float64)
        if not isinstance(value, np.ndarray):
            raise MessageError(where, f"expected an array, got {type(value).__name__}")
        if value.dtype.kind == "b" or value.dtype.kind not in "iuf":
            raise MessageError(where, f"expected numbers, got dtype {value.dtype}")
        if self.kind == "i" and value.dtype.kind == "f":
            if value.size and not np.all(np.isfinite(value) & (value == np.round(value))):
                raise MessageError(where, "expected integers")
        if value.ndim != len(self.shape) or any(s is not None and s != n for s, n in zip(self.shape, value.shape)):
            want = "(" + ", ".join("*" if s is None else str(s) for s in self.shape) + ")"
            raise MessageError(where, f"wrong shape {tuple(value.shape)}, expected {want}")
        if self.kind == "f":
            value = value.astype(np.float64, copy=False)
            if self.finite and not np.all(np.isfinite(value)):
                bad = np.argwhere(~np.isfinite(value))[0]
                raise MessageError(where, f"NaN or inf at index {tuple(int(b) for b in bad)}")
        else:
            value = value.astype(np.int64, copy=False)
        return value


@dataclass(frozen=True)
class Scalar:
    type: type  # float, int, str, bool
    choices: tuple[Any, ...] | None = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo itself is outside (value > lo)

    def check(self, value: Any, where: str) -> Any:
        t = self.type
        ok = (isinstance(value, bool) if t is bool else
              isinstance(value, (int, float)) and not isinstance(value, bool) if t is float else
              isinstance(value, int) and not isinstance(value, bool) if t is int else isinstance(value, t))
        if not ok:
            raise MessageError(where, f"expected {t.__name__}, got {type(value).__name__}")
        if t is float:
            value = float(value)
            if not np.isfinite(value):
                raise MessageError(where, "NaN or inf")
        if self.choices is not None and value not in self.choices:
            raise MessageError(where, f"unknown value {short(repr(value))}; one of {list(self.choices)}")
        if (self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
                or self.hi is not None and value > self.hi):
            raise MessageError(where, f"{value!r} outside {'(' if self.lo_open else '['}{self.lo}, {self.hi}]")
        return value


@dataclass(frozen=True)
class Items:
    """A list of numbers, each checked as ``item`` (its type and bounds), returned as a tuple
    (a configuration tuple field, e.g. plan.clearance_ladder)."""

    item: Scalar
    max_len: int = 64

    def check(self, value: Any, where: str) -> tuple:
        if _is_nd(value):
            value = _unpack_nd(value, where)
        if isinstance(value, np.ndarray):
            value = value.tolist() if value.ndim == 1 else None
        if not isinstance(value, (list, tuple)):
            raise MessageError(where, f"expected a list of numbers, got {type(value).__name__}")
        if len(value) > self.max_len:
            raise MessageError(where, f"{len(value)} items, at most {self.max_len}")
        return tuple(self.item.check(v, f"{where}[{i}]") for i, v in enumerate(value))


@dataclass(frozen=True)
class Any_:
    """Free-form value (e.g. a parameter-override map checked elsewhere)."""

    def check(self, value: Any, where: str) -> Any:
        return value


@dataclass(frozen=True)
class Schema:
    """A map with required and optional fields; unknown fields are errors."""

    required: dict[str, Any] = field(default_factory=dict)
    optional: dict[str, Any] = field(default_factory=dict)
    one_of: tuple[str, ...] = ()  # exactly one of these (optional) keys must be present

    def check(self, value: Any, where: str = "") -> dict[str, Any]:
        if not isinstance(value, dict):
            raise MessageError(where, f"expected a map, got {type(value).__name__}")
        out: dict[str, Any] = {}
        for k in value:
            if k == "v" and not where:
                continue
            if k not in self.required and k not in self.optional:
                known = sorted([*self.required, *self.optional])
                raise MessageError(_join(where, short(str(k), 60)), f"unknown field (known: {', '.join(known) or 'none'})")
        for k, spec in self.required.items():
            if k not in value:
                raise MessageError(_join(where, k), "missing field")
            out[k] = spec.check(value[k], _join(where, k))
        for k, spec in self.optional.items():
            if k in value and value[k] is not None:
                out[k] = spec.check(value[k], _join(where, k))
        if self.one_of:
            present = [k for k in self.one_of if k in out]
            if len(present) != 1:
                raise MessageError(where or "message", f"exactly one of {list(self.one_of)} is required, got {present or 'none'}")
        return out


def schema_of(conf_class: type) -> Schema:
    """The wire schema of a configuration section (e.g. ``schema_of(PlanConf)``, the planner's
    ``params``): every field optional, typed, with its Literal choices and bounds
    (``reach.shared.config.specs``); tuple fields are lists whose items have the bounds."""
    out: dict[str, Any] = {}
    for name, s in config.specs(conf_class).items():
        if s.type is tuple:
            out[name] = Items(Scalar(s.item, None, s.lo, s.hi, s.lo_open))
        else:
            out[name] = Scalar(s.type, s.choices, s.lo, s.hi, s.lo_open)
    return Schema(optional=out)


def schema_of_keys(keys: dict[str, str]) -> dict[str, Any]:
    """Wire fields for request fields that set configuration keys (name -> ``section.key``, e.g.
    ``config.LEARN_FLAGS``): each typed, with the choices and bounds of the field it sets."""
    out: dict[str, Any] = {}
    for name, key in keys.items():
        section, key_name = key.split(".", 1)
        s = config.specs(type(getattr(config.Config(), section)))[key_name]
        out[name] = Scalar(s.type, s.choices, s.lo, s.hi, s.lo_open)
    return out


def _join(a: str, b: str) -> str:
    return f"{a}.{b}" if a else b


def decode(payload: bytes, schema: Schema) -> dict[str, Any]:
    """Decode ``payload`` and check it against ``schema``; raises MessageError."""
    return schema.check(decode_raw(payload))


def check_reply(msg: dict[str, Any]) -> dict[str, Any]:
    """Raise RemoteError if ``msg`` is an error reply."""
    if "error" in msg:
        e = msg["error"]
        retry = e.get("retry_after_s")
        raise RemoteError(e.get("code", "error"), e.get("message", ""), e.get("field", ""),
                          float(retry) if isinstance(retry, (int, float)) else None)
    return msg


class RemoteError(RuntimeError):
    """An error reply from a service; ``retry_after_s`` (s) comes with code ``busy``."""

    def __init__(self, code: str, message: str, field: str = "", retry_after_s: float | None = None):
        super().__init__(f"[{code}] {message}")
        self.code, self.message, self.field, self.retry_after_s = code, message, field, retry_after_s

