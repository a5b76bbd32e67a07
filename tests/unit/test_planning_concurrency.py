"""Two threads plan on one PlanGraph at once (each with its own Scratch from a pool) and get
exactly the serial answers: the graph holds no scratch state."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np

from reach.shared.config import PlanConf
from reach.shared.planning import GoalImage, PlanGraph, ScratchPool, StartImage, plan

from synth_maps import bundle_map, held_out_tasks


def tasks(n: int):
    m = bundle_map(400, seed=3)
    S, G = held_out_tasks(m, n, seed=6)
    out = []
    for k, (s, g) in enumerate(zip(S, G)):
        mode = "faithful" if k % 4 == 3 else "default"
        goal = GoalImage.graded([int(g)]) if mode == "faithful" else GoalImage.seeded([int(g)])
        out.append((StartImage.of(int(s)), goal, dataclasses.replace(PlanConf(), mode=mode)))
    return PlanGraph(m.B), out


def answer(graph: PlanGraph, pool: ScratchPool, task) -> tuple:
    start, goal, conf = task
    with pool.take() as scratch:
        r = plan(graph, start, goal, conf, scratch)
    return r.neurons.tolist(), r.reason, r.waves, r.touched


def test_two_threads_on_one_graph_get_the_serial_answers():
    graph, work = tasks(80)
    pool = ScratchPool(graph.n)
    serial = [answer(graph, pool, t) for t in work]
    assert sum(len(p) > 1 for p, *_ in serial) > 20  # plans that moved, not only trivial ones
    results: dict[int, list] = {0: [], 1: []}
    barrier = threading.Barrier(2)

    def worker(i: int) -> None:
        barrier.wait()
        for _ in range(2):  # each thread plans everything, twice, both at the same time
            results[i].append([answer(graph, pool, t) for t in (work if i == 0 else work[::-1])])

    threads = [threading.Thread(target=worker, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for run in results[0]:
        assert run == serial
    for run in results[1]:
        assert run == serial[::-1]
    with pool.take() as s1, pool.take() as s2:
        assert s1 is not s2 and s1.clean and s2.clean
