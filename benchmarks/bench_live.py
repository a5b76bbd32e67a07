"""Live reaching over Zenoh against the same loop in this process (issue 12's figures).

    .venv/bin/python benchmarks/bench_live.py --home HOME                 # CURRENT model, 100 pairs
    .venv/bin/python benchmarks/bench_live.py --home HOME --pairs 20 --rt-steps 400   # quicker

Not collected by pytest. It starts a router, sim 0 on the lockstep clock, sim 1 on the real-time
clock and the reacher (REACH_HOME=HOME, a free loopback port), and runs:

  properties  --pairs (start pose, arc target) pairs of tests/reach_pairs.py (seed 123, the closed
              loop's protocol); per pair a plain reach, then the event half-way (half the plain
              reach's main-move steps): goal switched to the pair's second target (``switch``),
              goal removed (``vanish``), a push dq = PUSH rad/s on the shoulder joints (``push``).
              Over Zenoh the outside client sends the event when the status says the reach is
              half-way; the loop takes it a step or two later (lockstep runs at CPU speed), and the
              in-process reference (LiveReach on a SimBody, the same code) applies it at the step
              where the Zenoh run took it. Arrival: the reacher's phase (``arrived``; ``stopped``
              for vanish); distance: the sim's hand after the reach, to the goal in force.
  timing      every command of those reaches: sensed state received -> command sent (ms, the
              reacher's own clock; the loop's compute and its Zenoh publish).
  real time   reaches on sim 1 (real-time clock) until --rt-steps control steps have passed: the
              sim's missed deadlines and the commands that arrived after their step.

Writes the section ``live`` of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

from conftest import Procs, free_port  # noqa: E402
from reach.services.common import store  # noqa: E402
from reach.services.common.zenoh_io import call, open_session, wait_alive  # noqa: E402
from reach.shared import config  # noqa: E402
from reach.shared.babbling import babble  # noqa: E402
from reach.shared.body.sim import Sim  # noqa: E402
from reach.shared.planning.closed_loop import SimBody  # noqa: E402
from reach.shared.planning.live import Body, Goal, LiveReach  # noqa: E402
from reach.shared.planning.reach_planner import ReachPlanner  # noqa: E402
from reach.shared.wire import codec, keys  # noqa: E402
from reach_pairs import draw_pairs  # noqa: E402
from results import table, write_section  # noqa: E402

PUSH = np.array([3.0, -2.0, 0.0, 0.0, 0.0])  # rad/s, shoulder pitch and roll
ENDS = ("arrived", "stopped", "failed")


class Remote:
    """The outside client: goals, pushes, the status stream, the sim's hand."""

    def __init__(self, session) -> None:
        self.s = session
        self.items: list[dict] = []
        self.sub = session.declare_subscriber(keys.REACHER_STATUS,
                                              lambda m: self.items.append(codec.decode_raw(m.payload.to_bytes())))

    def reach(self, q0, target, sim=0, event=None, at=None) -> tuple[dict, list[dict], int | None]:
        """One reach; ``event`` ("switch", g2) | ("vanish", None) | ("push", dq) sent when the
        status step reaches ``at``. Returns (end status, its statuses, the step the event took)."""
        call(self.s, keys.sim(sim, "reset"), {"q": q0})
        self.items.clear()
        n = call(self.s, keys.REACHER_GOAL, {"target": np.asarray(target), "sim": sim}, timeout=30)["reach"]
        sent, took = event is None, None
        self.sent_at = None  # the status step the client had seen when it sent the event
        t0 = time.monotonic()
        while True:
            mine = [x for x in self.items if x.get("reach") == n]
            if mine and mine[-1]["phase"] in ENDS:
                break
            if not sent and mine and mine[-1].get("step", 0) >= at:
                kind, arg = event
                self.sent_at = mine[-1]["step"]
                if kind == "switch":
                    call(self.s, keys.REACHER_GOAL, {"target": arg})
                elif kind == "vanish":
                    call(self.s, keys.REACHER_GOAL, {"stop": True})
                else:
                    call(self.s, keys.sim(sim, "push"), {"dq": arg})
                    seen = [x for x in self.items if x.get("reach") == n]
                    took = seen[-1]["step"] + 1  # the sim applies it before its next step
                sent = True
            if time.monotonic() - t0 > 120:
                raise RuntimeError(f"reach {n} did not end: {mine[-1:] or None}")
            time.sleep(0.002)
        mine = [x for x in self.items if x.get("reach") == n]
        ev = [x["step"] for x in mine if x.get("event") in ("goal", "stop")]
        return mine[-1], mine, (ev[0] if ev else took)

    def hand(self, sim=0) -> np.ndarray:
        return call(self.s, keys.sim(sim, "state"))["hand"]


def local_reach(live: LiveReach, sim: Sim, q0, target, event=None, at=None) -> tuple[dict, list[dict]]:
    """The same reach in this process; the event applied when the main loop polls at step ``at``."""
    sim.reset(q0)
    body = SimBody(sim)
    polls = {"k": 0}

    def poll():
        k, polls["k"] = polls["k"], polls["k"] + 1
        if event is None or k != at:
            return None
        kind, arg = event
        if kind == "push":
            sim.data.qvel[:5] += arg
            return None
        return Goal(None if kind == "vanish" else np.asarray(arg))

    sts: list[dict] = []
    end = live.run(np.asarray(target), Body(body.sense, body.act), poll, sts.append)
    return end, sts


def travel(sts: list[dict], final_hand: np.ndarray) -> float:
    """How far the hand went from where it was when the stop took effect to where it rests (m)."""
    at = [x for x in sts if x.get("event") == "stop" and x.get("hand") is not None]
    return float(np.linalg.norm(np.asarray(final_hand) - np.asarray(at[0]["hand"]))) if at else float("nan")


def after_event_ms(sts: list[dict]) -> list[float]:
    """The latency of the first command after each goal event: carried by the next status that
    carries any (a status is published before its step's command)."""
    out = []
    for i, x in enumerate(sts):
        if x.get("event") in ("goal", "stop"):
            nxt = [y["loop_ms"][0] for y in sts[i + 1:] if y.get("loop_ms")]
            out += nxt[:1]
    return out


def summarise(rows: list[dict]) -> list[list[str]]:
    out = []
    for name in ("plain", "switch", "vanish", "push"):
        for where in ("zenoh", "local"):
            r = [x for x in rows if x["case"] == name and x["where"] == where]
            if not r:
                continue
            want = "stopped" if name == "vanish" else "arrived"
            ok = np.mean([x["phase"] == want for x in r])
            d = 100 * np.array([x["d"] for x in r])
            d = d[np.isfinite(d)]  # a stop that came after the main move has no travel to measure
            extra = ""
            if name == "vanish":  # over the stops taken during the main move (after it there is no move to stop)
                took = [x for x in r if x.get("lag", 0) is not None]
                extra = (f"moves after the stop <= 2: {np.mean([x['after'] <= 2 for x in took]):.0%} of {len(took)}; "
                         "distance = the hand's travel after the stop")
            if where == "zenoh" and name != "plain":
                lags = [x["lag"] for x in r if x.get("lag") is not None]
                late = sum(1 for x in r if x.get("lag") is None)
                extra += ((f"; " if extra else "") + f"event taken {np.median(lags):.0f} steps (median), "
                          f"{max(lags)} at most after the client sent it" if lags else "") + (
                    f"; {late} events came after the main move (the lockstep sim runs at CPU speed, a main move in "
                    f"tens of ms: the client's reaction missed it) and were taken while correcting" if late else "")
            ratio = ""
            if where == "zenoh":
                ref = [x for x in rows if x["case"] == name and x["where"] == "local"]
                if ref:
                    ok_l = np.mean([x["phase"] == want for x in ref])
                    med_l = 100 * np.nanmedian([x["d"] for x in ref])
                    ratio = f"{ok / ok_l if ok_l else float('nan'):.2f} / {np.median(d) / med_l if med_l else float('nan'):.2f}"
            out.append([name, where, len(r), f"{ok:.0%} {want}", f"{np.median(d):.3f}", f"{np.mean(d):.3f}",
                        f"{np.mean(np.array(d) <= 1.0):.0%}", f"{np.mean([x['subs'] for x in r]):.1f}", ratio, extra])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--home", required=True, help="REACH_HOME with a CURRENT model")
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--rt-steps", dest="rt_steps", type=int, default=1000)
    a = ap.parse_args()
    cfg = config.load(None, [])
    home = Path(a.home).resolve()
    rp = ReachPlanner(store.load_model(home), cfg.task.dt)
    pairs = draw_pairs(cfg, rp, a.pairs, seed=a.seed)
    qs = babble.start_poses(cfg, 8)
    live = LiveReach(rp, cfg.plan, cfg.loop, cfg.correct, cfg.task.dt)
    sim = Sim(cfg)
    tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"bench_live_{os.getpid()}"
    tmp.mkdir(parents=True, exist_ok=True)
    procs = Procs(tmp, free_port())
    procs.env["REACH_HOME"] = str(home)
    rows: list[dict] = []
    try:
        procs.start("router", "reach.services.router")
        procs.start("sim-0", "reach.services.sim", "--id", "0", sets=["stream.clock=lockstep"])
        procs.start("sim-1", "reach.services.sim", "--id", "1")
        procs.start("reacher", "reach.services.reacher")
        with open_session(config.load(None, procs.sets), connect_timeout_ms=10000) as session:
            wait_alive(session, [("sim", "0"), ("sim", "1"), ("reacher", "0")], timeout=120)
            remote = Remote(session)
            latency: list[float] = []  # every command after a reach's first
            first_ms: list[float] = []  # a reach's first command (the goal's spreading in it)
            event_ms: list[float] = []  # the first command after a goal event took effect
            t0 = time.perf_counter()
            for i, (s0, g1, g2, _) in enumerate(pairs):
                q0 = qs[s0]
                end, sts = local_reach(live, sim, q0, g1)
                rows.append(dict(case="plain", where="local", phase=end["phase"], d=np.linalg.norm(sim.state().hand - g1),
                                 subs=end["submovements"], after=0))
                zend, zsts, _ = remote.reach(q0, g1)
                latency += [v for x in zsts for v in x.get("loop_ms", [])]
                first_ms += [x["first_ms"] for x in zsts[-1:] if "first_ms" in x]
                rows.append(dict(case="plain", where="zenoh", phase=zend["phase"], d=np.linalg.norm(remote.hand() - g1),
                                 subs=zend["submovements"], after=0))
                main_steps = max(x["step"] for x in sts if x["phase"] in ("moving", "stopping"))
                mid = max(2, main_steps // 2)
                for case, ev, goal in (("switch", ("switch", g2), g2), ("vanish", ("vanish", None), None),
                                       ("push", ("push", PUSH), g1)):
                    zend, zsts, took = remote.reach(q0, g1, event=ev, at=mid)
                    latency += [v for x in zsts for v in x.get("loop_ms", [])]
                    event_ms += after_event_ms(zsts)
                    h = remote.hand()
                    zd = np.linalg.norm(h - goal) if goal is not None else travel(zsts, h)
                    lend, lsts = local_reach(live, sim, q0, g1, event=ev, at=took if took is not None else mid)
                    lh = sim.state().hand
                    ld = np.linalg.norm(lh - goal) if goal is not None else travel(lsts, lh)

                    def after(stl, end):
                        at = [x for x in stl if x.get("event") == "stop"]
                        mv = [x for x in stl if x["phase"] in ("moving", "stopping")]
                        return (mv[-1]["moves"] - at[0]["moves"]) if at and mv else 99
                    rows.append(dict(case=case, where="zenoh", phase=zend["phase"], d=zd, subs=zend["submovements"],
                                     after=after(zsts, zend), lag=(took - remote.sent_at) if took is not None else None))
                    rows.append(dict(case=case, where="local", phase=lend["phase"], d=ld, subs=lend["submovements"],
                                     after=after(lsts, lend)))
                print(f"pair {i + 1}/{len(pairs)} ({time.perf_counter() - t0:.0f} s)", flush=True)
            # the real-time clock: reaches on sim 1 until rt_steps control steps have passed
            missed0 = None
            states: list[dict] = []
            sub = session.declare_subscriber(keys.sim(1, "state"),
                                             lambda m: states.append(codec.decode_raw(m.payload.to_bytes())))
            rt_reaches, rt_late, j = 0, 0, 0
            t_rt = time.perf_counter()
            while not states or states[-1]["k"] - states[0]["k"] < a.rt_steps:
                s0, g1, _, _ = pairs[j % len(pairs)]
                j += 1
                end, zsts, _ = remote.reach(qs[s0], g1, sim=1)
                rt_reaches += 1
                rt_late = end.get("late", rt_late)
                if missed0 is None and states:
                    missed0 = states[0]["missed"]
            sub.undeclare()
            rt_steps = states[-1]["k"] - states[0]["k"]
            rt_missed = states[-1]["missed"] - (missed0 or 0)
            rt_wall = time.perf_counter() - t_rt
    finally:
        procs.stop_all()

    lat = np.array(latency)
    props = summarise(rows)
    heads = ["case", "where", "reaches", "ended as wanted", "median cm", "mean cm", "within 1 cm",
             "submovements (mean)", "zenoh / local: ended, median", ""]
    print(table(heads, props))
    def ms(v: list[float]) -> str:
        v = np.asarray(v)
        return (f"{np.median(v):.2f} ms median, {np.percentile(v, 99):.2f} ms p99, {v.max():.1f} ms max over "
                f"{v.size} commands") if v.size else "none"
    timing = [["sensed state -> command sent (reacher), every command after a reach's first", ms(lat),
               "lockstep sim 0"],
              ["the same, the first command after a goal change or removal", ms(event_ms), "lockstep sim 0"],
              ["the same, a reach's first command (the goal's spreading in it)", ms(first_ms), "lockstep sim 0"],
              ["real-time clock", f"{rt_missed} missed deadlines in {rt_steps} control steps ({rt_wall:.0f} s, "
               f"{rt_reaches} reaches); {rt_late} commands late (reacher's count, cumulative)", "sim 1, 50 ms steps"]]
    print(table(["what", "figure", "where"], timing))
    body = (table(heads, props) + "\n\n" + table(["what", "figure", "where"], timing) +
            f"\n\nModel {rp.model.version} ({rp.model.n_neurons:,} neurons); {len(pairs)} pairs of tests/reach_pairs.py, "
            f"seed {a.seed}; push dq = {PUSH.tolist()} rad/s; event half-way (half the plain reach's main-move "
            "steps); distances are the sim's hand after the reach to the goal in force (cm). local: the same "
            "LiveReach on a SimBody in this process, the event at the step where the Zenoh run took it.")
    write_section("live", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
