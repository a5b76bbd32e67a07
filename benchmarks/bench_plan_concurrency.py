"""Plans from four concurrent clients against one (issue 14: ">= 1.8x the throughput of one on 2
cores, answers identical to serial ones"), in process and over the services.

    .venv/bin/python benchmarks/bench_plan_concurrency.py --model HOME [--tests 300] [--rounds 5]

The same held-out goals and starts (the first --tests of the home's test dataset, its CURRENT
model), in rounds (the machine's speed drifts from minute to minute here, so each ratio is taken
within a round; which of 1 and 4 clients goes first alternates by round). Both places send the
goals in tests/load_plans.py's order: client i of c sends goal (i + j c) mod n for j < n, so each
client sends n requests and 4 clients spread over all goals alike:

- in process: ReachPlanner.plan from 1 thread, then from 4;
- over the services: a router and a planner service (REACH_HOME = a copy of HOME's models, rerun
  off; its 4 worker threads share one ReachPlanner), 1 client, then 4, each a thread with its own
  Zenoh session (tests/load_plans.py's clients), all on the same cores.

Every answer is compared with the serial in-process one (neurons and commands; reason too in
process). Writes section plan_concurrency of docs/benchmarks.md. The service processes are killed
by PID whatever happens. (Worker processes instead of threads were built and measured slower on
this 2-core machine: branch plan-processes, docs/measurements/planning.md.)
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from bench_plan import load_tests, machine_note  # noqa: E402
from results import table, write_section  # noqa: E402


def cpu_times() -> tuple[int, int, int]:
    """(steal, idle, total) jiffies of all CPUs since boot (/proc/stat)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return v[7], v[3] + v[4], sum(v)


class Phase:
    """Plans and seconds of one way (1 or 4 clients) over the rounds, and the machine meanwhile:
    the share of CPU time the hypervisor took (steal) and the share left idle."""

    def __init__(self) -> None:
        self.rates: list[float] = []
        self.plans = self.seconds = 0.0
        self.steal = self.idle = self.total = 0

    def add(self, plans: int, seconds: float, c0: tuple, c1: tuple) -> None:
        self.rates.append(plans / seconds)
        self.plans += plans
        self.seconds += seconds
        self.steal += c1[0] - c0[0]
        self.idle += c1[1] - c0[1]
        self.total += c1[2] - c0[2]

    def rate(self) -> float:
        return self.plans / self.seconds


def order(i: int, callers: int, n: int) -> list[int]:
    """The goals caller i of ``callers`` sends, in order: tests/load_plans.run's (i + j callers) mod n."""
    return [(i + j * callers) % n for j in range(n)]


def throughput(fn, n: int, callers: int) -> tuple[float, list[list]]:
    """(plans per second, each caller's (goal, answer) pairs): ``callers`` threads, each calling
    fn(k) for its n goals k in :func:`order`."""
    out: list[list] = [[] for _ in range(callers)]
    barrier = threading.Barrier(callers + 1)

    def caller(i: int) -> None:
        barrier.wait()
        out[i] = [(k, fn(k)) for k in order(i, callers, n)]

    ts = [threading.Thread(target=caller, args=(i,)) for i in range(callers)]
    for t in ts:
        t.start()
    barrier.wait()
    t0 = time.perf_counter()
    for t in ts:
        t.join()
    return callers * n / (time.perf_counter() - t0), out


def in_process(home: Path, n: int, rounds: int) -> tuple[dict, bool, list, np.ndarray, np.ndarray, dict]:
    """({"1", "4": Phase}, every answer the serial one's, the serial answers, goals (n, 3) m,
    starts (n, 5) rad, {version, n, dataset} of the model): the in-process rounds."""
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning.reach_planner import ReachPlanner
    cfg = config.load()
    conf = cfg.plan
    rp = ReachPlanner(store.load_model(home, None), cfg.task.dt)
    name, G, Q = load_tests(home, None, n)
    n = len(G)
    info = dict(version=rp.model.version, n=rp.model.n_neurons, dataset=name)

    def plan(k: int) -> tuple:
        p = rp.plan(conf, target=G[k], start_joints=Q[k])
        return p.neurons.tolist(), p.reason, p.commands.tobytes()

    serial = [plan(k) for k in range(n)]  # also the warm-up
    res = {"1": Phase(), "4": Phase()}
    same = True
    for r in range(rounds):
        for callers in ((1, 4) if r % 2 == 0 else (4, 1)):
            c0 = cpu_times()
            tp, out = throughput(plan, n, callers)
            res[str(callers)].add(callers * n, callers * n / tp, c0, cpu_times())
            same &= all(a == serial[k] for o in out for k, a in o)
        print(f"  in process, round {r}: 1 thread {res['1'].rates[-1]:.0f}/s, 4 threads {res['4'].rates[-1]:.0f}/s",
              flush=True)
    return res, same, serial, G, Q, info


def over_services(home: Path, G: np.ndarray, Q: np.ndarray, serial: list, rounds: int) -> tuple[dict, bool]:
    """({"1", "4": Phase}, every reply the serial in-process answer's): the rounds over a router
    and a planner service started here (killed by process group at the end)."""
    import load_plans as L
    from conftest import Procs, free_port
    from reach.services.common.zenoh_io import open_session, wait_alive
    from reach.shared import config
    reqs = [{"goal": {"target": G[k].tolist()}, "start": {"joints": Q[k].tolist()}, "record": False}
            for k in range(len(G))]
    res = {"1": Phase(), "4": Phase()}
    same = True
    tmp = Path(tempfile.mkdtemp(prefix="reach-conc-"))
    procs = Procs(tmp, free_port())
    sessions = []
    try:
        procs.start("router", "reach.services.router")
        (tmp / "home").mkdir(parents=True, exist_ok=True)
        shutil.copytree(home / "models", tmp / "home" / "models", symlinks=True)
        planner = procs.start("planner", "reach.services.planner")
        cfg = config.load(None, procs.sets)
        sessions = [open_session(cfg, connect_timeout_ms=10000) for _ in range(4)]
        wait_alive(sessions[0], [("planner", "0")], timeout=120)
        want = []
        for k, q in enumerate(reqs):  # also the warm-up
            w = L.answer(L.ask(sessions[0], q, 120))
            want.append(w)
            same &= w[0] not in ("none", "error") and (w[2], w[3]) == (serial[k][0], serial[k][2])
        for r in range(rounds):
            for clients in ((1, 4) if r % 2 == 0 else (4, 1)):
                c0 = cpu_times()
                load = L.run(sessions, reqs, want, clients=clients, per_client=len(reqs), planner_pid=planner.pid)
                res[str(clients)].add(load.plans, load.seconds, c0, cpu_times())
                same &= load.failed == 0 and load.wrong == 0
            print(f"  over the services, round {r}: 1 client {res['1'].rates[-1]:.0f}/s, 4 clients "
                  f"{res['4'].rates[-1]:.0f}/s", flush=True)
    finally:
        for s in sessions:
            s.close()
        procs.stop_all()
        shutil.rmtree(tmp, ignore_errors=True)
    return res, same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=os.environ.get("REACH_HOME"), help="a REACH_HOME with a model")
    ap.add_argument("--tests", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    if a.model is None:
        ap.error("--model HOME (or $REACH_HOME) is required")
    import torch
    torch.set_num_threads(1)  # as the planner service does
    home = Path(a.model).resolve()
    note = machine_note()
    inp, same_in, serial, G, Q, info = in_process(home, a.tests, a.rounds)
    svc, same_svc = over_services(home, G, Q, serial, a.rounds)

    def pct(x: int, tot: int) -> str:
        return f"{100 * x / max(1, tot):.0f}"

    def row(where: str, res: dict, same: bool) -> list:
        one, four = res["1"], res["4"]
        r = np.array(four.rates) / np.array(one.rates)
        return [where, f"{one.rate():.0f}", f"{four.rate():.0f}", f"{four.rate() / one.rate():.2f}",
                f"{np.median(r):.2f} ({r.min():.2f}-{r.max():.2f})", " ".join(f"{x:.2f}" for x in r),
                f"{pct(one.idle, one.total)} / {pct(four.idle, four.total)}",
                f"{pct(one.steal, one.total)} / {pct(four.steal, four.total)}", "yes" if same else "NO"]

    rows = [row("in process (threads)", inp, same_in), row("over the services", svc, same_svc)]
    hdr = ["where", "1 client, plans/s", "4 clients, plans/s", "4 clients / 1, all rounds pooled",
           "per round: median (range)", "rounds", "CPU idle %, 1 / 4 clients", "CPU steal %, 1 / 4 clients",
           "answers identical to serial"]
    print(table(hdr, rows))
    write_section("plan_concurrency", table(hdr, rows), dict(
        title="plan_concurrency (issue 14: four concurrent clients against one)",
        note=(f"`benchmarks/bench_plan_concurrency.py --model HOME --tests {a.tests} --rounds {a.rounds}`: the "
              f"first {len(G)} held-out goals of {info['dataset']} from their starts, model {info['version']} "
              f"({info['n']:,} neurons), each client sending "
              f"{len(G)} requests in tests/load_plans.py's order (client i of c: goal (i + j c) mod n), 1 and 4 "
              "clients first in alternate rounds; plans/s are all rounds' plans over all their time (pooled), per round the ratio of "
              "the round's 4 clients to its 1; CPU idle and steal (the hypervisor's share) are of both cores' "
              "time meanwhile (/proc/stat). In "
              "process the clients are threads on one ReachPlanner; over the services each is a thread with its "
              "own Zenoh session (tests/load_plans.py) and the planner service serves them on its 4 worker "
              "threads, the clients, the router and the service on the same cores. " + note)))


if __name__ == "__main__":
    main()
