"""The CLI's live commands: ``reach reach`` (a live closed-loop reach through the reacher
service, its goal changed or removed) and ``reach push`` (a push on a sim's arm)."""

from __future__ import annotations

import sys

from reach.shared.errors import ReachError


def cmd_reach(args, cfg) -> int:
    """A live reach (or, with --stop, the goal removed); prints the phases and the end."""
    from reach.client import connect
    try:
        with connect(cfg) as c:
            if args.stop:
                out = c.goal(None)
                print("goal removed" if out["accepted"] else "no reach is running")
                return 0
            if args.no_wait:
                out = c.goal(args.target, args.sim, args.corrections)
                print(f"reach {out['reach']}: goal set")
                return 0
            seen: list[str] = []

            def on_status(st: dict) -> None:
                if not seen or seen[-1] != st["phase"]:
                    seen.append(st["phase"])
                    d = st.get("distance_m")
                    print(f"  {st['phase']:<10} step {st.get('step', 0):>4}"
                          + (f"  {100 * d:.2f} cm from the target" if d is not None else ""), flush=True)

            end = c.reach(args.target, args.sim, args.corrections, on_status, args.timeout)
    except ReachError as e:
        print(f"reach: {e}", file=sys.stderr)
        return 1
    d = end.get("distance_m")
    print(f"reach {end['reach']}: {end['phase']}" + (f" ({end['reason']})" if end.get("reason") else "")
          + (f", {100 * d:.3f} cm from the target" if d is not None else "")
          + f", {end.get('submovements', 0)} submovements, {end.get('moves', 0)} moves")
    return 0 if end["phase"] == "arrived" else 1


def cmd_push(args, cfg) -> int:
    """Push the arm of sim --sim by the joint-velocity impulse --dq (rad/s), or its hand with
    --force (N) for --duration s."""
    from reach.client import connect
    try:
        with connect(cfg) as c:
            out = c.push(args.dq, args.sim, args.force, args.duration)
    except ReachError as e:
        print(f"reach: {e}", file=sys.stderr)
        return 1
    print(f"sim {args.sim}: pushed (push {out['pushes']})")
    return 0
