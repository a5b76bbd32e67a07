"""Hypothesis strategies that make bad requests for every queryable, and the rule every reply
must follow (tests/service/test_fuzz.py runs ~1,000 of them, benchmarks/campaign_fuzz.py 10,000).

Every generated request is bad by construction, so every reply must be an error reply: a
valid request with one field replaced by a value that field does not allow (wrong type or shape,
NaN/inf, out of bounds, huge, deeply nested, a map where a number goes, ...), a valid request
plus an unknown field, or a payload that is not a request at all (random msgpack values, maps
without the schema version, bytes that are not msgpack, nesting hundreds deep, a payload over
the size limit). :func:`verdict` says what is wrong with a reply (None: nothing): no reply in
time, an ok reply to a bad request, code ``internal`` (a bug), or an error that names no field.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack
from hypothesis import strategies as st

from reach.shared.wire import codec, keys

Q0 = [0.3, -0.3, 0.2, 0.8, 0.3]
CMD = [Q0 + [0.0] * 5] * 3  # a valid execute: hold Q0 for three samples
SIZE_LIMIT = 1 << 20  # zenoh.max_request_bytes of the fuzzed services (1 MiB: oversize is cheap)
SERVICES = ("sim", "babbler", "learner", "planner", "evaluator", "reacher")


@dataclass(frozen=True)
class Target:
    """One queryable: its service, key, a valid request, and the schema its fields follow."""

    service: str
    key: str
    base: dict[str, Any]
    schema: codec.Schema


def targets(out_dir: str) -> dict[str, Target]:
    """Every queryable of issue 15's list; ``out_dir``: where an evaluator run may write."""
    from reach.services.babbler.service import RUN as BABBLE
    from reach.services.evaluator.service import RUN as EVALUATE
    from reach.services.learner.service import TRAIN
    from reach.services.planner.service import PLAN, STATUS
    from reach.services.reacher.service import GOAL
    from reach.services.sim.service import EXECUTE, FK, PUSH, RESET, STATE
    plan = {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": Q0}, "params": {"mode": "default"},
            "execute": False, "record": False,
            "obstacles": [{"sphere": {"centre": [0.2, 0.0, 0.5], "radius": 0.02}}], "margin": 0.01}
    return {
        "sim/execute": Target("sim", keys.sim(0, "execute"), {"cmd": CMD, "start": Q0, "margin": 0.01,
                                                                "obstacles": []}, EXECUTE),
        "sim/fk": Target("sim", keys.sim(0, "fk"), {"q": Q0}, FK),
        "sim/reset": Target("sim", keys.sim(0, "reset"), {"q": Q0}, RESET),
        "sim/state": Target("sim", keys.sim(0, "state"), {}, STATE),
        "sim/push": Target("sim", keys.sim(0, "push"), {"dq": [0.5, 0.0, 0.0, 0.0, 0.0]}, PUSH),
        "babbler/run": Target("babbler", keys.BABBLER_RUN, {"episodes": 2, "starts": 1, "seed": 5, "kind": "train"},
                              BABBLE),
        "learner/train": Target("learner", keys.LEARNER_TRAIN, {"dataset": "none-such", "latent_dim": 5, "phi": 3,
                                                                  "variant": "lnr", "set": ["ae.max_updates=10"]},
                                TRAIN),
        "planner/plan": Target("planner", keys.PLANNER_PLAN, plan, PLAN),
        "planner/status": Target("planner", keys.PLANNER_STATUS, {}, STATUS),
        "evaluator/run": Target("evaluator", keys.EVALUATOR_RUN,
                                {"experiments": ["E1"], "quick": True, "out": out_dir, "sim": 0,
                                 "sizes": {"train": 10, "test": 5}, "conditions": [3], "seeds": [1]}, EVALUATE),
        "reacher/goal": Target("reacher", keys.REACHER_GOAL, {"target": [0.45, 0.35, 0.084], "sim": 0,
                                                               "params": {"mode": "default"}, "corrections": 0},
                               GOAL),
    }


# --- bad values -------------------------------------------------------------------------------

def nested(depth: int, leaf: Any = 0) -> Any:
    for _ in range(depth):
        leaf = [leaf]
    return leaf


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
junk_scalar = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**64 - 1), st.floats(),
                        st.text(max_size=40), st.binary(max_size=40))
junk = st.recursive(junk_scalar, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                         st.dictionaries(st.text(max_size=10), inner, max_size=4)),
                    max_leaves=12)
huge = st.one_of(st.just("x" * 300_000), st.just([1.5] * 40_000), st.just(b"\x00" * 500_000),
                 st.integers(50, 300).map(nested),
                 st.just({"nd": 1, "dtype": "<f8", "shape": [10**9, 10**9], "data": b"\x00" * 64}))


def nd(shape: list[int], dtype: str = "<f8", data: bytes | None = None) -> dict[str, Any]:
    n = math.prod(shape) * 8 if data is None else 0
    return {"nd": 1, "dtype": dtype, "shape": shape, "data": data if data is not None else b"\x00" * n}


bad_nd = st.one_of(st.builds(nd, st.lists(st.integers(-3, 7), max_size=3), st.sampled_from(["<U4", "|O", "<c16", "V8",
                                                                                              "bogus", "<f8"]),
                             # never a whole number of float64s: "<f8" with random bytes could be valid
                             st.binary(max_size=64).filter(lambda b: len(b) % 8 != 0)),
                   st.fixed_dictionaries({"nd": st.just(1), "dtype": junk, "shape": junk, "data": junk}))


def not_a(kind: type) -> st.SearchStrategy:
    """Values of any type but ``kind`` (bools are not numbers here)."""
    def wrong(v: Any) -> bool:
        if kind is float:
            return isinstance(v, bool) or not isinstance(v, (int, float))
        if kind is int:
            return isinstance(v, bool) or not isinstance(v, int)
        return not isinstance(v, kind) or (kind is int and isinstance(v, bool))
    return st.one_of(junk, huge).filter(wrong)


def bad_scalar(spec: codec.Scalar, name: str) -> st.SearchStrategy:
    out = [not_a(spec.type)]
    if spec.type in (int, float):
        if spec.type is float:
            out.append(st.sampled_from([math.nan, math.inf, -math.inf]))
        num = st.integers if spec.type is int else (lambda **k: st.floats(allow_nan=False, allow_infinity=False, **k))
        if spec.lo is not None:
            lo = int(math.ceil(spec.lo)) - 1 if spec.type is int else spec.lo
            out.append(num(max_value=lo, min_value=-2**63) if spec.type is int else
                       num(max_value=spec.lo, exclude_max=not spec.lo_open))
        if spec.hi is not None and spec.hi < 2**64 - 1:  # msgpack's integers end at 2^64 - 1
            out.append(num(min_value=int(spec.hi) + 1, max_value=2**64 - 1) if spec.type is int else
                       num(min_value=spec.hi, exclude_min=True))
        if name in ("seed", "starts", "sim") and spec.lo is None:  # no negative seeds, no 5 starts
            out.append(st.integers(-2**63, -1) if name != "starts" else
                       st.integers(-2**63, 2**63 - 1).filter(lambda s: s not in (1, 8)))
    if spec.type is str:
        if spec.choices is not None:
            out.append(st.text(max_size=20).filter(lambda s: s not in spec.choices))
        if name in ("out", "dataset", "version"):  # paths that cannot be made or are not names
            out.append(st.sampled_from(["a\x00b", "/proc/1/nope/out", "/dev/null/out", "../../../../etc",
                                        "", "x" * 5000]))
    return st.one_of(*out)


def bad_array(spec: codec.Array, name: str) -> st.SearchStrategy:
    def right_shape(fill: float) -> Any:
        dims = [3 if s is None else s for s in spec.shape]
        v: Any = fill
        for d in reversed(dims):
            v = [v] * d
        return v
    wrong_shape = st.lists(st.lists(finite, min_size=0, max_size=12), min_size=0, max_size=4).filter(
        lambda v: not (len(spec.shape) == 2 and v and all(len(r) == spec.shape[1] for r in v)
                       and spec.shape[1] is not None))
    out = [not_a(list).filter(lambda v: not (isinstance(v, (int, float)) and spec.shape == ())), bad_nd, wrong_shape,
           st.sampled_from([math.nan, math.inf, -math.inf]).map(right_shape),
           st.lists(st.one_of(st.text(max_size=3), st.none(), st.lists(finite, max_size=2)), min_size=1, max_size=6)]
    if name in ("cmd", "start", "q", "joints"):  # joint angles outside every limit
        out.append(st.sampled_from([10.0, -10.0, 1e300]).map(right_shape))
    return st.one_of(*out)


def bad_any(name: str) -> st.SearchStrategy:
    """Bad values of the free-form fields, which their handlers check."""
    if name == "q":
        return st.one_of(bad_array(codec.Array((5,)), "q"), bad_array(codec.Array((None, 5)), "q"))
    if name == "experiments":
        return st.one_of(not_a(list), st.just([]), st.lists(st.one_of(junk_scalar, st.text(max_size=6)), min_size=1,
                                                             max_size=3).filter(lambda v: not _known_exps(v)))
    if name == "conditions":  # for E1 (|A'| in [2, 10]); a number as text ("5") is a valid condition
        not_scalar = st.one_of(junk, huge).filter(lambda v: isinstance(v, bool) or not isinstance(v, (int, float, str)))
        letters = st.text(alphabet="abcdefghijklmopqrstuvwxyz", min_size=1, max_size=8)  # no n: no "nan", "inf"
        return st.one_of(not_a(list), st.lists(st.one_of(not_scalar, letters, st.integers(11, 10**6),
                                                         st.integers(-10**6, 1)), min_size=1, max_size=3))
    if name == "seeds":
        return st.one_of(not_a(list), st.lists(st.one_of(not_a(int), st.integers(-2**63, -1)), min_size=1, max_size=3))
    if name == "set":
        return st.one_of(not_a(list), st.lists(st.one_of(not_a(str), st.text(max_size=30).filter(lambda s: "=" not in s),
                                                         st.sampled_from(["ae.nope=1", "ae.latent_dim=abc",
                                                                          "bundle.phi=1e9", "=", "a.b.c=1"])),
                                               min_size=1, max_size=3))
    return not_a(object)


def _known_exps(v: list) -> bool:
    return all(isinstance(x, str) and x.upper() in {"E1", "E2", "E3", "E3A", "E3B", "E4", "E5", "E5B", "E6", "E8",
                                                    "ALL"} for x in v)


def bad_value(spec: Any, name: str, base: Any) -> st.SearchStrategy:
    if isinstance(spec, codec.Scalar):
        return bad_scalar(spec, name)
    if isinstance(spec, codec.Array):
        return bad_array(spec, name)
    if isinstance(spec, codec.Schema):
        return st.one_of(not_a(dict).filter(lambda v: v is not None), bad_request(spec, base or {}))
    if isinstance(spec, codec.Any_):
        return bad_any(name)
    # the obstacles list
    return st.one_of(not_a(list).filter(lambda v: v is not None), st.lists(junk.filter(lambda v: v is not None),
                                                                           min_size=1, max_size=3),
                     st.builds(lambda k, v: [{k: v}], st.sampled_from(["box", "sphere", "capsule", "cube"]), junk))


@st.composite
def bad_request(draw: Any, schema: codec.Schema, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with one field made bad, or an unknown field added (exactly-one groups kept valid)."""
    req = dict(base)
    fields = {**schema.required, **schema.optional}
    names = [k for k in fields if k in base or k in schema.required]
    if not names or draw(st.integers(0, 9)) == 0:
        req[draw(st.text(min_size=1, max_size=12).filter(lambda k: k not in fields and k != "v"))] = draw(junk)
        return req
    name = draw(st.sampled_from(names))
    bad = bad_value(fields[name], name, base.get(name))
    # an optional field set to None counts as absent (codec.Schema): that is no bad value
    req[name] = draw(bad if name in schema.required else bad.filter(lambda v: v is not None))
    return req


def payload_junk() -> st.SearchStrategy:
    """Payloads that are not a request at all: bytes and msgpack values of any kind."""
    not_map = junk.filter(lambda v: not isinstance(v, dict))
    no_version = st.dictionaries(st.text(max_size=8).filter(lambda k: k != "v"), junk, max_size=4)
    wrong_version = st.builds(lambda v, m: {**m, "v": v}, junk.filter(lambda v: v != 1 or isinstance(v, bool)),
                              st.dictionaries(st.text(max_size=8), junk, max_size=3))
    raw = st.one_of(st.binary(min_size=1, max_size=64), st.integers(100, 2000).map(lambda d: b"\x91" * d + b"\x00"),
                    st.integers(100, 2000).map(lambda d: b"\x82\xa1v\x01\xa1x" + b"\x81\xa1a" * d + b"\x00"),
                    st.just(b"\xc6\xff\xff\xff\xff"),  # a bin32 header claiming 4 GiB
                    st.just(b"\x82\xa1v\x01\xa1x\xc4\x00" + b"\x00" * (SIZE_LIMIT + 1)))  # over the size limit
    return st.one_of(raw, st.one_of(not_map, no_version, wrong_version).map(pack))


def pack(msg: Any) -> bytes:
    return msgpack.packb(msg, use_bin_type=True)


def payloads(t: Target) -> st.SearchStrategy:
    """Bad payloads for target ``t``: a bad request (three in four) or junk."""
    return st.one_of(bad_request(t.schema, t.base).map(lambda r: pack({"v": 1, **r})),
                     bad_request(t.schema, t.base).map(lambda r: pack({"v": 1, **r})),
                     bad_request(t.schema, t.base).map(lambda r: pack({"v": 1, **r})), payload_junk())


# --- the rule -------------------------------------------------------------------------------------

def verdict(reply: Any) -> str | None:
    """What is wrong with the reply to a bad request (None: a proper error reply)."""
    if reply is None:
        return "no reply in time"
    if reply.ok is not None:
        return "accepted: an ok reply to a bad request"
    try:
        err = codec.decode_raw(reply.err.payload.to_bytes())["error"]
    except Exception as e:  # noqa: BLE001 - any undecodable error reply is the finding
        return f"undecodable error reply ({e})"
    if err.get("code") == "internal":
        return f"internal error: {err.get('message')}"
    if not err.get("field"):
        return f"error naming no field: [{err.get('code')}] {err.get('message')}"
    if not err.get("message"):
        return f"error without a message: {err}"
    return None


def ask(session: Any, key: str, payload: bytes, timeout: float = 30.0) -> Any:
    """The first reply to ``payload`` on ``key`` (None when none came)."""
    for r in session.get(key, payload=payload, timeout=timeout):
        return r
    return None


# --- the services under fuzz ----------------------------------------------------------------------

def start_stack(procs: Any, models: Path) -> Any:
    """Start sim 0, babbler, learner, planner (with the stored ``models``) and evaluator on
    ``procs`` (conftest.Procs, its router up), the request size limit at SIZE_LIMIT."""
    procs.sets.append(f"zenoh.max_request_bytes={SIZE_LIMIT}")
    shutil.copytree(models, procs.tmp / "home" / "models")
    procs.start("sim-0", "reach.services.sim", "--id", "0")
    for name in SERVICES[1:]:
        procs.start(name, f"reach.services.{name}")
    return procs


def program(service: str) -> str:
    return "sim-0" if service == "sim" else service


def valid_answer(session: Any, name: str) -> Any:
    """A valid request's reply to target ``name``, reduced to what must not change (the service
    answers correctly). The evaluator's is its answer to an unknown experiment (a full run takes
    minutes): it shows the service still serves."""
    from reach.services.common.zenoh_io import call
    if name == "reacher/goal":
        # stop when none runs: not accepted, and the count of reaches shows that no bad request began one
        r = call(session, keys.REACHER_GOAL, {"stop": True})
        return r["accepted"], r["reach"]
    if name.startswith("sim/"):
        return call(session, keys.sim(0, "fk"), {"q": Q0})["hand"].tolist()
    if name == "babbler/run":
        # a test set: a training set would become the learner's default dataset
        return call(session, keys.BABBLER_RUN, {"episodes": 2, "starts": 1, "seed": 5, "kind": "test"},
                    timeout=120)["episodes"]
    if name == "learner/train":
        return call(session, keys.LEARNER_MODEL, {})["manifest"]["version"]
    if name.startswith("planner/"):
        p = call(session, keys.PLANNER_PLAN, {"goal": {"target": [0.45, 0.35, 0.084]}, "start": {"joints": Q0},
                                               "record": False}, timeout=60)
        return p["model"], p["neurons"].tolist(), call(session, keys.PLANNER_STATUS, {})["model"]
    try:
        call(session, keys.EVALUATOR_RUN, {"experiments": ["E99"]})
    except codec.RemoteError as e:
        return e.code, e.field
    return "accepted E99"
