"""Ask the reach planner for a reach over Zenoh, with nothing but zenoh and msgpack.

    python examples/plan_client.py 0.45 0.35 0.084 [--router tcp/127.0.0.1:7447] [--execute]
    python examples/plan_client.py --request '{"goal": {"target": [0.4, 0.2]}}'   # any request
"""

import argparse
import json

import msgpack
import zenoh


def array(m):
    """Decode reach's array map {"nd": 1, "dtype", "shape", "data"} without numpy."""
    import struct
    fmt = {"<f8": "d", "<f4": "f", "<i8": "q", "<i4": "i"}[m["dtype"]]
    flat = list(struct.unpack("<%d%s" % (len(m["data"]) // struct.calcsize(fmt), fmt), m["data"]))
    if len(m["shape"]) == 2:
        cols = m["shape"][1]
        return [flat[i:i + cols] for i in range(0, len(flat), cols)]
    return flat


def main():
    p = argparse.ArgumentParser()
    p.add_argument("target", type=float, nargs="*", help="x y z in metres (chest frame)")
    p.add_argument("--request", help="send this JSON request as it is (to see the error replies)")
    p.add_argument("--router", default="tcp/127.0.0.1:7447")
    p.add_argument("--execute", action="store_true")
    args = p.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.router]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if args.request:
        request = {"v": 1, **json.loads(args.request)}
    else:
        request = {"v": 1, "goal": {"target": args.target}, "execute": args.execute}
    with zenoh.open(conf) as session:
        for reply in session.get("reach/planner/plan", payload=msgpack.packb(request), timeout=30.0):
            if reply.ok is not None:
                plan = msgpack.unpackb(reply.ok.payload.to_bytes())
                hand = array(plan["predicted_hand"])
                print(f"reached={plan['reached']} steps={plan['steps']} model={plan['model']} "
                      f"commands={plan['commands']['shape']} predicted final hand={[round(x, 4) for x in hand[-1]]}")
                if "distance_m" in plan:
                    print(f"executed: {plan['distance_m'] * 100:.2f} cm from the target")
            else:
                err = msgpack.unpackb(reply.err.payload.to_bytes())["error"]
                print(f"error {err['code']}: {err['message']}")


if __name__ == "__main__":
    main()
