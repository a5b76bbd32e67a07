"""A live closed-loop reach over Zenoh, with nothing but zenoh and msgpack: set a goal, watch the
status stream, change the goal half-way (or push the arm), wait for the end.

    python examples/live_client.py 0.45 0.35 0.084 [--router tcp/127.0.0.1:7447] [--sim 0]
    python examples/live_client.py 0.45 0.35 0.084 --then 0.5 0.1 0.084   # a new goal half-way
    python examples/live_client.py 0.45 0.35 0.084 --push 3 -2 0 0 0      # a push half-way (rad/s)
    python examples/live_client.py --stop                                 # remove the goal
"""

import argparse
import json
import threading
import time

import msgpack
import zenoh


def ask(session, key, request):
    """One query; the reply's map, or raise with the service's error."""
    for reply in session.get(key, payload=msgpack.packb({"v": 1, **request}), timeout=30.0):
        if reply.ok is not None:
            return msgpack.unpackb(reply.ok.payload.to_bytes())
        err = msgpack.unpackb(reply.err.payload.to_bytes())["error"]
        raise SystemExit(f"error {err['code']}: {err['message']}")
    raise SystemExit(f"no reply on {key}: is `reach up` running?")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("target", type=float, nargs="*", help="x y z in metres (chest frame)")
    p.add_argument("--then", type=float, nargs=3, help="a new goal half-way")
    p.add_argument("--push", type=float, nargs=5, help="a joint-velocity impulse half-way (rad/s)")
    p.add_argument("--stop", action="store_true", help="remove the goal of the running reach")
    p.add_argument("--sim", type=int, default=0)
    p.add_argument("--router", default="tcp/127.0.0.1:7447")
    args = p.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.router]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as session:
        if args.stop:
            print(ask(session, "reach/reacher/goal", {"stop": True}))
            return
        statuses, ended = [], threading.Event()

        def on_status(sample):
            st = msgpack.unpackb(sample.payload.to_bytes())
            statuses.append(st)
            if st["phase"] in ("arrived", "stopped", "failed"):
                ended.set()

        sub = session.declare_subscriber("reach/reacher/status", on_status)
        n = ask(session, "reach/reacher/goal", {"target": args.target, "sim": args.sim})["reach"]
        print(f"reach {n} to {args.target}")
        sent, phase = not (args.then or args.push), None
        deadline = time.monotonic() + 120
        while not ended.wait(0.05) and time.monotonic() < deadline:
            mine = [s for s in statuses if s.get("reach") == n]
            if mine and mine[-1]["phase"] != phase:
                phase = mine[-1]["phase"]
                print(f"  step {mine[-1]['step']:3d} {phase:10s} {100 * mine[-1].get('distance_m', 0):6.2f} cm")
            if not sent and mine and mine[-1]["step"] >= 10:
                if args.then:
                    ask(session, "reach/reacher/goal", {"target": args.then})
                    print(f"  new goal {args.then}")
                else:
                    ask(session, f"reach/sim/{args.sim}/push", {"dq": args.push})
                    print(f"  pushed {args.push}")
                sent = True
        sub.undeclare()
        end = [s for s in statuses if s.get("reach") == n and s["phase"] in ("arrived", "stopped", "failed")]
        if not end:
            raise SystemExit("the reach did not end within 120 s")
        e = end[-1]
        print(f"{e['phase']}: {100 * e['distance_m']:.3f} cm from the target, {e['submovements']} submovements, "
              f"{e['moves']} moves, {e['step']} control steps")


if __name__ == "__main__":
    main()
