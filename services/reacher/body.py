"""The arm as the reacher sees it over Zenoh: the sim's streamed state in, streamed commands out.

``sense / act`` of shared/planning/live.py over the sim's streaming keys
(services/sim/service.py): ``act(cmd (T, 10))`` sends rows 1.. one control step each (row k's
spline begins at row k-1, the client's efference copy) and waits, after each, for the state of
the step that applied it (``cmd_seq``); ``sense()`` returns the newest state's motor-sensory
vector. The same code runs on the sim's real-time clock (a step every task.dt; a command that
misses its step is counted in ``late``) and on lockstep (a step per command). No transport here:
``publish(msg)`` sends a command, ``query_state()`` asks the sim for its state, ``on_state(msg)``
is fed every streamed state.
"""

from __future__ import annotations

from collections import deque

import threading
import time
from typing import Any, Callable

import numpy as np


class NoState(RuntimeError):
    """The sim stopped streaming (no state within the timeout)."""


class StreamBody:
    def __init__(self, publish: Callable[[dict[str, Any]], None], query_state: Callable[[], dict[str, Any]],
                 dt: float, timeout_s: float = 2.0) -> None:
        self.publish, self.query_state, self.dt = publish, query_state, dt
        self.timeout_s = timeout_s
        self._cond = threading.Condition()
        self._latest: dict[str, Any] | None = None
        self._seq = 0
        self.late = 0  # commands that missed the control step they were sent for
        # state received -> next command sent, per command (the last 1000; n_timed counts them all)
        self.latency_ms: deque[float] = deque(maxlen=1000)
        self.n_timed = 0
        self.first_ms: float | None = None  # the same for a reach's first command (its planning included)
        self._first = False
        self._t_state = 0.0

    # -- from the sim ---------------------------------------------------------------------------
    def on_state(self, msg: dict[str, Any]) -> None:
        with self._cond:
            if self._latest is None or msg.get("k", 0) >= self._latest.get("k", 0) or msg.get("k", 0) <= 1:
                self._latest = msg
                self._t_state = time.perf_counter()
                self._cond.notify_all()

    def begin(self) -> dict[str, Any]:
        """The arm's state now, asked for (the lockstep clock streams nothing before a command)."""
        st = self.query_state()
        with self._cond:
            if self._latest is None or st.get("k", 0) >= self._latest.get("k", 0):
                self._latest = {**st, "cmd_seq": -1}
                self._t_state = time.perf_counter()
            # commands are numbered after what the sim applied last, so cmd_seq compares
            self._seq = max(self._seq, int(self._latest.get("cmd_seq", -1)) + 1)
            self._first, self.first_ms = True, None
            return self._latest

    def _wait(self, pred: Callable[[dict[str, Any]], bool]) -> dict[str, Any]:
        deadline = time.monotonic() + self.timeout_s
        with self._cond:
            while self._latest is None or not pred(self._latest):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise NoState(f"no state from the sim within {self.timeout_s} s")
                self._cond.wait(left)
            return self._latest

    # -- the body's callables -------------------------------------------------------------------
    def sense(self) -> np.ndarray:
        with self._cond:
            if self._latest is None:
                raise NoState("no state yet: call begin() first")
            return np.asarray(self._latest["a"], np.float64)

    def act(self, cmd: np.ndarray) -> None:
        cmd = np.asarray(cmd, np.float64)
        for i in range(1, len(cmd)):
            self._seq += 1
            seq = self._seq
            with self._cond:
                k0 = self._latest.get("k", 0) if self._latest else 0
                ms = 1e3 * (time.perf_counter() - self._t_state)
                if self._first:  # the goal's spreading and read-out are in this one: kept apart
                    self.first_ms, self._first = ms, False
                else:
                    self.latency_ms.append(ms)
                    self.n_timed += 1
            self.publish({"q": cmd[i, :5], "qd": cmd[i, 5:], "seq": seq, "from": cmd[i - 1]})
            st = self._wait(lambda s: int(s.get("cmd_seq", -1)) >= seq or
                            (s.get("rejected") and int(s.get("k", 0)) > k0))
            if int(st.get("cmd_seq", -1)) < seq:
                raise RuntimeError(f"the sim refused a command: {st.get('rejected')}")
            if int(st.get("k", 0)) > k0 + 1:  # the sim stepped without it first: it came late
                self.late += 1
