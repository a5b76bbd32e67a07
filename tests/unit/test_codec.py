import msgpack
import numpy as np
import pytest

from reach.shared.wire import codec
from reach.shared.wire.codec import Array, MessageError, Scalar, Schema

GOAL = Schema(optional={"target": Array((3,)), "state": Array((23,))}, one_of=("target", "state"))
PLAN = Schema(required={"goal": GOAL}, optional={"start": Schema(optional={"joints": Array((5,))}),
                                                 "mode": Scalar(str, ("default", "faithful"))})


def test_roundtrip_arrays_keep_dtype_shape_and_values():
    msg = {"a": np.arange(12, dtype=np.float32).reshape(3, 4), "b": np.array([1, 2], np.int64),
           "c": np.zeros((0, 5)), "s": "x", "n": 3, "nested": {"m": np.eye(2)}}
    out = codec.decode_raw(codec.encode(msg))
    assert out["v"] == codec.SCHEMA_VERSION
    for k in ("a", "b", "c"):
        assert out[k].dtype == msg[k].dtype and out[k].shape == msg[k].shape
        np.testing.assert_array_equal(out[k], msg[k])
    np.testing.assert_array_equal(out["nested"]["m"], np.eye(2))
    out["a"][0, 0] = 5.0  # decoded arrays are writable copies


def test_arrays_travel_as_raw_bytes_not_lists():
    raw = msgpack.unpackb(codec.encode({"a": np.ones(1000)}))
    assert raw["a"]["nd"] == 1 and isinstance(raw["a"]["data"], bytes) and len(raw["a"]["data"]) == 8000


def test_plain_lists_are_accepted_for_vectors():
    payload = msgpack.packb({"v": 1, "goal": {"target": [0.4, 0.2, 0.1]}})
    req = codec.decode(payload, PLAN)
    assert req["goal"]["target"].dtype == np.float64 and req["goal"]["target"].shape == (3,)


@pytest.mark.parametrize("msg, field, words", [
    ({"goal": {"target": [0.4, 0.2]}}, "goal.target", "wrong shape"),
    ({"goal": {"target": [0.4, float("nan"), 0.1]}}, "goal.target", "NaN"),
    ({"goal": {"target": [0.4, float("inf"), 0.1]}}, "goal.target", "NaN or inf"),
    ({"goal": {"target": ["a", 1, 2]}}, "goal.target", "numbers"),
    ({}, "goal", "missing"),
    ({"goal": {"target": [1, 2, 3]}, "speed": 3}, "speed", "unknown field"),
    ({"goal": {}}, "goal", "exactly one"),
    ({"goal": {"target": [1, 2, 3], "state": [0] * 23}}, "goal", "exactly one"),
    ({"goal": {"target": [1, 2, 3]}, "mode": "fast"}, "mode", "unknown value"),
    ({"goal": {"target": [1, 2, 3]}, "mode": 3}, "mode", "expected str"),
    ({"goal": {"target": [1, 2, 3]}, "start": {"joints": [[1, 2, 3, 4, 5]]}}, "start.joints", "wrong shape"),
])
def test_strict_decode_names_the_field(msg, field, words):
    with pytest.raises(MessageError) as e:
        codec.decode(codec.encode(msg), PLAN)
    assert e.value.field == field and words in str(e.value)


def test_version_and_envelope_errors():
    with pytest.raises(MessageError, match="missing schema version"):
        codec.decode(msgpack.packb({"goal": {}}), PLAN)
    with pytest.raises(MessageError) as e:
        codec.decode(msgpack.packb({"v": 99}), PLAN)
    assert e.value.code == "version"
    with pytest.raises(MessageError, match="not a msgpack"):
        codec.decode(b"\xc1\xc1", PLAN)
    with pytest.raises(MessageError, match="must be a map") as e:
        codec.decode(msgpack.packb([1, 2]), PLAN)
    assert e.value.field == "payload"
    for v in (True, 1.0):  # equal to 1 in Python, but not the version
        with pytest.raises(MessageError) as e:
            codec.decode(msgpack.packb({"v": v, "goal": {"target": [1, 2, 3]}}), PLAN)
        assert e.value.code == "version" and e.value.field == "v"


def test_error_reply_roundtrip():
    with pytest.raises(codec.RemoteError) as e:
        codec.check_reply(codec.decode_raw(codec.encode_error("no_model", "no model loaded", "")))
    assert e.value.code == "no_model"


def test_malformed_nd_map_is_named():
    bad = msgpack.packb({"v": 1, "goal": {"target": {"nd": 1, "dtype": "<f8", "shape": [4], "data": b"\0" * 8}}})
    with pytest.raises(MessageError):
        codec.decode(bad, PLAN)
