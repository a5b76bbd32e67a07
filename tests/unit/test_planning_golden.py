"""Golden plans: the neuron paths of both modes on a synthetic bundle map, hashed. A
restructuring of the planner must leave them bit-identical; a change of algorithm, default or
threshold changes the hash (and must say so)."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

from reach.shared.config import PlanConf
from reach.shared.planning import GoalImage, PlanGraph, ScratchPool, StartImage, plan

from synth_maps import bundle_map, held_out_tasks

# computed with the planner before it became a package (shared/planning/core.py), same inputs
GOLDEN = {"default": "ba4827317337111000eb0969b53032815ec749b5d7d5eb07a3592b5839d60e36",
          "faithful": "552e98c3ddf7365edf167d7862306d85c9f44bd0c83c431b71ed06746cf30908"}


def digest(mode: str) -> tuple[str, dict[str, int]]:
    m = bundle_map(300, seed=3)
    S, G = held_out_tasks(m, 200, seed=4)
    S, G = S[:60], G[:60]  # the first 60 (the draws depend on n)
    graph, pool = PlanGraph(m.B), ScratchPool(m.n)
    conf = dataclasses.replace(PlanConf(), mode=mode)
    h, reasons = hashlib.sha256(), {}
    for s, g in zip(S, G):
        goal = GoalImage.seeded([int(g)]) if mode == "default" else GoalImage.graded([int(g)])
        with pool.take() as scratch:
            r = plan(graph, StartImage.of(int(s)), goal, conf, scratch)
        h.update(np.asarray(r.neurons, np.int64).tobytes())
        h.update(f"|{r.reason}|{r.steps}|{r.waves}|{r.touched}|{r.first_move_update};".encode())
        reasons[r.reason] = reasons.get(r.reason, 0) + 1
    return h.hexdigest(), reasons


def test_default_mode_golden_paths():
    d, reasons = digest("default")
    assert reasons.get("goal", 0) > 30, reasons
    assert d == GOLDEN["default"], d


def test_faithful_mode_golden_paths():
    d, reasons = digest("faithful")
    assert len(reasons) >= 2, reasons
    assert d == GOLDEN["faithful"], d
