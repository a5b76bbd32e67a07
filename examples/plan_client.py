"""Ask the reach planner for a reach over Zenoh, with nothing but zenoh and msgpack.

    python examples/plan_client.py 0.45 0.35 0.084 [--router tcp/127.0.0.1:7447] [--execute]
    python examples/plan_client.py 0.45 0.35 0.084 --box 0.40 0.445 0.084 0.02 0.02 0.02 --execute
    python examples/plan_client.py --request '{"goal": {"target": [0.4, 0.2]}}'   # any request

--box CX CY CZ HX HY HZ and --sphere CX CY CZ R (chest frame, m; each may repeat) put obstacles in
the request: the planner plans around them and, with --execute, the sim executes in a scene that
has them and the reply counts the control steps with an arm-obstacle contact.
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
    p.add_argument("--box", type=float, nargs=6, action="append", default=[],
                   metavar=("CX", "CY", "CZ", "HX", "HY", "HZ"), help="an obstacle box: centre and half size, m")
    p.add_argument("--sphere", type=float, nargs=4, action="append", default=[], metavar=("CX", "CY", "CZ", "R"),
                   help="an obstacle sphere: centre and radius, m")
    args = p.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.router]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if args.request:
        request = {"v": 1, **json.loads(args.request)}
    else:
        request = {"v": 1, "goal": {"target": args.target}, "execute": args.execute}
        obstacles = ([{"box": {"centre": b[:3], "half_size": b[3:]}} for b in args.box]
                     + [{"sphere": {"centre": s[:3], "radius": s[3]}} for s in args.sphere])
        if obstacles:
            request["obstacles"] = obstacles
    with zenoh.open(conf) as session:
        for reply in session.get("reach/planner/plan", payload=msgpack.packb(request), timeout=30.0):
            if reply.ok is not None:
                plan = msgpack.unpackb(reply.ok.payload.to_bytes())
                hand = array(plan["predicted_hand"])
                print(f"reached={plan['reached']} steps={plan['steps']} model={plan['model']} "
                      f"commands={plan['commands']['shape']} predicted final hand={[round(x, 4) for x in hand[-1]]}")
                if "n_inhibited" in plan:  # planned around obstacles
                    print(f"obstacles: {plan['n_inhibited']} neurons inhibited at clearance {plan.get('clearance_m', 0.0)} m")
                if "distance_m" in plan:
                    print(f"executed: {plan['distance_m'] * 100:.2f} cm from the target")
                if "contacts" in plan:
                    print(f"contacts: {plan['contacts']} control steps touching {plan['contact_links'] or 'nothing'}")
            else:
                err = msgpack.unpackb(reply.err.payload.to_bytes())["error"]
                print(f"error {err['code']}: {err['message']}")


if __name__ == "__main__":
    main()
