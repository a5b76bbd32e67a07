"""Per-plan scratch arrays: what makes a plan cost O(touched part of the map), not O(N).

A plan marks the neurons it touches in (N,) arrays and restores them afterwards, so the arrays
are allocated once and reused; they are the only state a plan writes. Each concurrent plan needs
its own ``Scratch``: a ``ScratchPool`` hands one to each caller (threads included) and takes it
back clean.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Iterator

import numpy as np

UNREACHED = np.int32(np.iinfo(np.int32).max)  # weighted mode's dist of a neuron no activity has reached


class Scratch:
    """Scratch arrays for one plan at a time on a map of n neurons.

    wave: (n,) int32, the wavefront's arrival wave of each neuron, -1 = inactive.
    fired: (n,) bool, the refractory neurons of one plan (Alg. 2's fired_neurons).
    queue: (n,) int32, the wavefront's active neurons in arrival order (any content: written before
    it is read).
    Every user restores wave to -1 and fired to False before it lets go (``clean`` checks).
    on_nodes(nc): the same arrays for the compact map, where the compiled planners run.
    """

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.wave = np.full(self.n, -1, np.int32)
        self.fired = np.zeros(self.n, bool)
        self.queue = np.zeros(self.n, np.int32)
        self._dist: np.ndarray | None = None
        self._via: np.ndarray | None = None
        self._nodes: Scratch | None = None

    def on_nodes(self, nc: int) -> "Scratch":
        """The scratch of the compact map (PlanGraph.nodes, nc of them): a Scratch of nc neurons,
        made on first use and kept (a new one when nc changes)."""
        if self._nodes is None or self._nodes.n != nc:
            self._nodes = Scratch(nc)
        return self._nodes

    @property
    def dist(self) -> np.ndarray:
        """(n,) int32 arrival ticks of weighted mode, UNREACHED = not reached
        (made on first use: the other modes never pay its 4 bytes per neuron)."""
        if self._dist is None:
            self._dist = np.full(self.n, UNREACHED, np.int32)
        return self._dist

    @property
    def via(self) -> np.ndarray:
        """(n,) int32, weighted mode: the successor a neuron's activity came from, -1 = none."""
        if self._via is None:
            self._via = np.full(self.n, -1, np.int32)
        return self._via

    @property
    def clean(self) -> bool:
        """Whether wave, fired (and dist, via once made) are back to their rest state (O(n): for tests)."""
        rest = bool((self.wave == -1).all() and not self.fired.any())
        if self._dist is not None:
            rest = rest and bool((self._dist == UNREACHED).all() and (self.via == -1).all())
        if self._nodes is not None:
            rest = rest and self._nodes.clean
        return rest


class ScratchPool:
    """Scratch for any number of concurrent plans on one map of n neurons.

    ``with pool.take() as s:`` lends a Scratch no other caller holds (a new one when all are
    lent), and keeps it for the next caller afterwards: the pool grows to the largest number of
    plans that ran at once.
    """

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self._free: list[Scratch] = []
        self._lock = threading.Lock()

    @contextmanager
    def take(self) -> Iterator[Scratch]:
        with self._lock:
            s = self._free.pop() if self._free else None
        if s is None:
            s = Scratch(self.n)
        try:
            yield s
        finally:
            with self._lock:
                self._free.append(s)
