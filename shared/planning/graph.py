"""The bundle map B prepared for planning (paper V-D): B and its transpose, nothing mutable.

B is a ``scipy.sparse`` CSR matrix (N x N, float32, post x pre; see shared/learning/model.py):
``B[i, j] > 0`` means neuron j fired right after neuron i, so the successors n of r are the
non-zeros of row r of B (``F[r, n] = B[r, n]``, ``F = B.T``) and ``B @ beta`` carries activity
from later neurons back to earlier ones (backward spreading from the goal).

Prepare the map once with ``PlanGraph(B)`` (about the cost of one ``B.T.tocsr()``, see
docs/measurements/planning.md) and pass the graph when planning repeatedly. A PlanGraph shares
B's arrays and is never written after construction, so any number of threads may plan on it at
once, each with its own ``Scratch`` (shared/planning/scratch.py); build a new graph when B
changes (online learning).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from reach.shared.planning.scratch import Scratch


class PlanGraph:
    """B prepared for planning (read-only after construction).

    B: (N, N) CSR, row r = successors of r with weights F[r, n] = B[r, n], sorted indices, no
        stored entry <= 0 (a stored zero is no synapse).
    P: (N, N) CSR of B.T, row j = predecessors i of j (B[i, j] > 0): the wavefront's look-up.
    p_ends, b_ends: views P.indptr[1:], B.indptr[1:] (row ends, saves a temporary per wave).
    n: N. max_weight: the largest F[r, n] (0.0 for an empty map).
    nodes: (nc,) int64, the neurons with a synapse, in the compact map's order (``locality``:
    reverse Cuthill-McKee, else index order); local: (N,) int32, each neuron's position in nodes
    (-1: none); cB, cP: B and P on the nodes alone (nc x nc, indices local, each row's synapses
    in B's and P's order), where the compiled spreading and walk run. compact: False when built
    without it (nodes are every neuron, cB and cP are B and P, the planners run on the whole map).
    locality: whether the compact map's nodes are in locality order (False: index order, or no
    compact map).
    """

    def __init__(self, B: sp.spmatrix | sp.sparray, compact: bool = True, locality: bool = True) -> None:
        B = sp.csr_matrix(B)
        if B.shape[0] != B.shape[1]:
            raise ValueError(f"B must be square, got {B.shape}")
        if B.nnz and (B.data <= 0).any():  # a stored zero is no synapse (successors are > 0)
            B = B.copy()
            B.data[B.data < 0] = 0
            B.eliminate_zeros()
        if not B.has_sorted_indices:
            B = B.sorted_indices()
        self.B = B
        self.P = B.T.tocsr()
        self.p_ends = self.P.indptr[1:]
        self.b_ends = B.indptr[1:]
        self.n = int(B.shape[0])
        self.max_weight = float(B.data.max()) if B.nnz else 0.0
        # The compact map: the neurons with a synapse (nodes) and B, B.T over them
        # alone. The spreading and the walk run on it: their random reads (row starts, arrival
        # waves) then fall in arrays a quarter the size on a learned map (a quarter of the neurons
        # are connected), 1.0 -> 0.6 ms per spreading on the eight-start model (docs/measurements/
        # planning.md). Every row keeps its synapses' order, and the kernels' work depends only on
        # the order of the rows' synapses and of the goal group, never on the numbering, so a plan
        # on the compact map is the one on the whole map relabelled: the same to the neuron.
        # locality: the nodes in reverse Cuthill-McKee order of the undirected map (neighbours
        # near each other in memory), as a map's numbering may scatter its connected neurons
        # (docs/measurements/planning.md, section "Locality order").
        # compact=False: no compact map (every neuron a node, cB, cP are B, P), and the planners run
        # on the whole map as before it (tests and benchmarks compare the two)
        self.compact = bool(compact)
        self.locality = bool(compact and locality)
        self.nodes = (np.flatnonzero((np.diff(B.indptr) > 0) | (np.diff(self.P.indptr) > 0)).astype(np.int64)
                      if compact else np.arange(self.n, dtype=np.int64))
        if self.locality and self.nodes.size > 1:
            self.nodes = self.nodes[_rcm(B, self.P, self.nodes)]
        self.nc = int(self.nodes.size)
        self.local = np.full(self.n, -1, np.int32)  # neuron -> node, -1: no synapse
        self.local[self.nodes] = np.arange(self.nc, dtype=np.int32)
        self.cB, self.cP = ((_on_nodes(B, self.nodes, self.local), _on_nodes(self.P, self.nodes, self.local))
                            if compact else (B, self.P))
        self._gathered: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # id(mask) -> (mask, on the nodes)
        self._delays: dict[tuple[int, float], np.ndarray] = {}  # (id(P or cP), kappa) -> delays

    def delays(self, P: sp.csr_matrix, kappa: float) -> np.ndarray:
        """Weighted mode's delay in ticks of each synapse of P (this graph's P or cP), (nnz,)
        (weighted_kernels.delays): computed once per matrix and kappa, the last few kept."""
        if P is not self.P and P is not self.cP:
            raise ValueError("delays: P must be this graph's P or cP")
        key = (id(P), float(kappa))
        hit = self._delays.get(key)
        if hit is None:
            from reach.shared.planning.weighted_kernels import delays
            if len(self._delays) >= 8:
                self._delays.clear()
            hit = delays(P.data, kappa, 1.0 / self.max_weight if self.max_weight > 0 else 0.0)
            hit.flags.writeable = False
            self._delays[key] = hit
        return hit

    def gathered(self, blocked: np.ndarray) -> np.ndarray:
        """blocked (N,) bool on the compact map's nodes, (nc,) bool. A read-only mask (the
        planner's cached ones: ReachPlanner.inhibited) is gathered once and kept by identity, the
        last few; a writable one is gathered anew each time, as its caller may change it in place."""
        if blocked.flags.writeable:
            return np.ascontiguousarray(np.asarray(blocked, bool)[self.nodes])
        hit = self._gathered.get(id(blocked))
        if hit is not None and hit[0] is blocked:
            return hit[1]
        if len(self._gathered) >= 16:
            self._gathered.clear()
        out = np.ascontiguousarray(np.asarray(blocked, bool)[self.nodes])
        self._gathered[id(blocked)] = (blocked, out)
        return out

    def numbering(self, goal: np.ndarray, compact: bool = True) -> "Numbering":
        """The map a plan from the goal neurons ``goal`` (k,) runs on: the compact one when this
        graph has it, ``compact`` and every goal neuron has a synapse (a goal neuron off it would be
        lost), else the whole map."""
        if compact and self.compact and (self.local[goal] >= 0).all():
            return Numbering(self, self.nodes, self.cB, self.cP)
        return Numbering(self, None, self.B, self.P)

    def successors(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """(n (k,) int32, F[r, n] (k,) float32): the successors of neuron r (row r of B)."""
        lo, hi = self.B.indptr[r], self.B.indptr[r + 1]
        return self.B.indices[lo:hi], self.B.data[lo:hi]


@dataclass(frozen=True, eq=False)
class Numbering:
    """Where a plan's compiled kernels run, and the translation of neuron indices in and out.

    ids: (nc,) int64, the neuron at each position (PlanGraph.nodes), or None on the whole map
    (positions are neurons); B, P: the CSR matrices in that numbering.
    """

    g: PlanGraph
    ids: np.ndarray | None
    B: sp.csr_matrix
    P: sp.csr_matrix

    @property
    def compact(self) -> bool:
        return self.ids is not None

    def local(self, idx: np.ndarray) -> np.ndarray:
        """Neurons idx (k,) as positions (int64; -1 for a neuron off the compact map)."""
        idx = np.asarray(idx, np.int64)
        return idx if self.ids is None else self.g.local[idx].astype(np.int64)

    def neurons(self, k: np.ndarray) -> np.ndarray:
        """The neurons (int64) at positions k (k,)."""
        return (k if self.ids is None else self.ids[k]).astype(np.int64)

    def scratch(self, scratch: Scratch) -> Scratch:
        """The part of ``scratch`` in this numbering (Scratch.on_nodes on the compact map)."""
        return scratch if self.ids is None else scratch.on_nodes(self.g.nc)

    def mask(self, blocked: np.ndarray | None) -> np.ndarray:
        """The kernels' ``blocked`` argument for an (N,) mask ``blocked`` (None: (0,), none),
        indexed like their wave / dist arrays: on the compact map, the mask gathered onto the nodes.

        Why gathered: the kernels then read blocked[c] (0.36 MB on the eight-start map) for each
        touched synapse instead of an 8-byte node id and then the (N,) mask (1.5 MB), both at
        random; that cut the spreading of E8's validation plans by 28-31 %
        (docs/measurements/planning.md). The gathered mask is kept per read-only mask object
        (PlanGraph.gathered): the planner hands the same cached, read-only mask to every plan of a
        scene and clearance (GoalImage keeps the array itself), so the O(nodes) gather, 0.46 ms on
        the eight-start map, is paid once; a caller's writable mask is gathered at each plan."""
        if blocked is None:
            return _NO_BLOCKED
        if self.ids is None:
            return np.ascontiguousarray(blocked, bool)
        return self.g.gathered(blocked)


_NO_BLOCKED = np.zeros(0, bool)


def _rcm(B: sp.csr_matrix, P: sp.csr_matrix, nodes: np.ndarray) -> np.ndarray:
    """(nc,) int64: positions into ``nodes`` in reverse Cuthill-McKee order of the undirected
    map B + B.T restricted to them (scipy.sparse.csgraph; 1.5 s for 2.1e6 nodes and 7.7e6
    synapses here). Deterministic: the same map gives the same order."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee
    local = np.full(B.shape[0], -1, np.int64)
    local[nodes] = np.arange(nodes.size)
    S = (_on_nodes(B, nodes, local) + _on_nodes(P, nodes, local)).tocsr()
    return reverse_cuthill_mckee(S, symmetric_mode=True).astype(np.int64)


def _on_nodes(M: sp.csr_matrix, nodes: np.ndarray, local: np.ndarray) -> sp.csr_matrix:
    """M (N, N) CSR restricted to the rows and columns ``nodes`` (every row outside them is empty
    and every stored column is one of them): row k is M's row nodes[k], its synapses in M's order
    (not re-sorted: the kernels break ties by that order), columns renumbered by ``local``. Its
    data is shared with M when the nodes are in index order."""
    if nodes.size < 2 or (np.diff(nodes) > 0).all():  # index order: M's arrays as they lie
        indptr = np.append(M.indptr[nodes], M.indptr[-1]).astype(M.indptr.dtype)
        return sp.csr_matrix((M.data, local[M.indices], indptr), shape=(nodes.size, nodes.size))
    lens = np.diff(M.indptr)[nodes]
    indptr = np.zeros(nodes.size + 1, M.indptr.dtype)
    np.cumsum(lens, out=indptr[1:])
    src = np.repeat(M.indptr[nodes] - indptr[:-1], lens) + np.arange(indptr[-1], dtype=M.indptr.dtype)
    out = sp.csr_matrix((M.data[src], local[M.indices[src]], indptr), shape=(nodes.size, nodes.size))
    out.has_sorted_indices = False  # rows in M's synapse order, not by column: scipy must not assume sorted
    return out


def as_graph(B: PlanGraph | sp.spmatrix | sp.sparray) -> PlanGraph:
    """B itself if it is already a PlanGraph, else a new one (O(nnz): prepare once when planning
    repeatedly)."""
    return B if isinstance(B, PlanGraph) else PlanGraph(B)
