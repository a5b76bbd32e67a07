"""The wire format: msgpack codec with strict schemas, and every Zenoh key expression."""
