"""Streamed control of one Sim: a command in force, latest wins, a watchdog, pushes.

The sim service's streaming side (services/sim/service.py) is a thin shell around this: it feeds
``command`` from the ``reach/sim/<id>/command`` key, ``push`` from the push query, and calls
``step`` once per control step (``task.dt``): every ``dt`` of wall time on the real-time clock, once
per received command on the lockstep clock. Each step publishes the state it returns.

A command is the motor state [q_cmd (5), qd_cmd (5)] the arm should be in at the end of the next
control step; the sim interpolates to it from the command in force (the cubic Hermite of
``Sim.execute``, without the settle hold), or from the row ``from_row`` the client gives (a
client that restarts from the sensed pose after a push says where its spline begins). The newest
command wins; one that would break a limit (positions, commanded or implied velocity: the checks
of ``Sim.execute``) is refused and the refusal is reported in the state (``rejected``).

Watchdog: when no fresh command came for ``watchdog_steps`` control steps, the arm holds where
it is (position servo on the sensed joints, zero velocity) until a new command arrives, so a
client that dies or stalls leaves the arm still, not running on its last velocity.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from reach.shared.body import arm, features
from reach.shared.body.sim import CommandError, Sim, validate_command
from reach.shared.config import StreamConf

N_J = arm.N_ACTIVE
_LIM = arm.LIMITS[:N_J]
REST_QD = 1e-3  # rad/s: an arm slower than this on every joint is at rest
_VMAX = 1.9 * arm.VEL_LIMITS[:N_J]  # below the sim's 2x refusal


@dataclass
class Pending:
    row: np.ndarray  # (10,) [q_cmd, qd_cmd] at the end of the next step
    seq: int
    from_row: np.ndarray | None  # (10,) where the spline begins, None: the command in force


class SimStream:
    """One control step at a time on ``sim``; thread-safe (a lock around every call)."""

    def __init__(self, sim: Sim, conf: StreamConf) -> None:
        self.sim, self.conf = sim, conf
        self.lock = threading.RLock()
        self._pending: Pending | None = None
        self.rejected: str | None = None  # the last refused command's reason, until one is applied
        self.rejected_count = 0
        self.seq_applied = -1
        self.steps = 0  # control steps since the stream began
        self.since_fresh = 0  # control steps since the last fresh command
        self.holding = True
        self.pushes = 0
        self._force = np.zeros(3)  # N, chest (world) frame, at the hand's body
        self.force_steps = 0  # control steps the force still acts
        # control steps stepped whatever the arm's speed: a force holds the arm still but away from
        # its command, where "at rest" would stop time for it (the force's steps and 2 s after)
        self.physics_steps = 0
        self._body_of: tuple[Any, int] = (None, 0)  # (model, the hand's body in it)
        self.resync()

    def resync(self) -> None:
        """Take the arm as it is now as the command in force, holding (after a reset or a batch
        execute moved the sim outside the stream)."""
        with self.lock:
            s = self.sim.state()
            self._in_force = np.concatenate([np.clip(s.q, _LIM[:, 0], _LIM[:, 1]), np.zeros(N_J)])
            self.holding, self._pending = True, None
            self.since_fresh = self.conf.watchdog_steps
            self.force_steps = self.physics_steps = 0
            self._apply_force(np.zeros(3))

    @property
    def in_force(self) -> np.ndarray:
        """The command row (10,) the arm is following now."""
        return self._in_force.copy()

    # -- inputs ----------------------------------------------------------------------------------
    def refuse(self, reason: str) -> None:
        """Report a command refused before it reached ``command`` (a malformed message)."""
        with self.lock:
            self.rejected, self.rejected_count = reason, self.rejected_count + 1

    def command(self, row: Any, seq: int = 0, from_row: Any = None) -> None:
        """The newest command (10,); raises CommandError for a bad one (the caller reports it).
        Only shape and finiteness are checked here; limits when it is applied (they depend on
        the spline's start, known then)."""
        row = np.asarray(row, np.float64)
        if row.shape != (2 * N_J,) or not np.all(np.isfinite(row)):
            raise CommandError("cmd", f"a command is [q_cmd (5), qd_cmd (5)], finite; got shape {row.shape}")
        fr = None
        if from_row is not None:
            fr = np.asarray(from_row, np.float64)
            if fr.shape != (2 * N_J,) or not np.all(np.isfinite(fr)):
                raise CommandError("from", f"from is [q (5), qd (5)], finite; got shape {fr.shape}")
        with self.lock:
            self._pending = Pending(row, int(seq), fr)

    def push(self, dq: Any) -> None:
        """Add the joint-velocity impulse dq (5,) rad/s to the arm now."""
        dq = np.asarray(dq, np.float64)
        if dq.shape != (N_J,) or not np.all(np.isfinite(dq)):
            raise CommandError("dq", f"dq is (5,) rad/s, finite; got shape {dq.shape}")
        if np.max(np.abs(dq)) > self.conf.max_push:
            j = int(np.argmax(np.abs(dq)))
            raise CommandError("dq", f"{arm.JOINTS[j]} {dq[j]:.3g} rad/s is above stream.max_push "
                                     f"({self.conf.max_push} rad/s)")
        with self.lock:
            self.sim.data.qvel[:N_J] += dq
            self.pushes += 1

    def push_force(self, force: Any, duration_s: float) -> None:
        """Push the hand with ``force`` (3,) N (chest frame, which is the sim's world frame) for
        ``duration_s`` s from the next control step on, a whole number of steps (at least one)."""
        force = np.asarray(force, np.float64)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise CommandError("force", f"force is (3,) N, finite; got shape {force.shape}")
        if float(np.linalg.norm(force)) > self.conf.max_force:
            raise CommandError("force", f"|force| {np.linalg.norm(force):.3g} N is above stream.max_force "
                                        f"({self.conf.max_force} N)")
        duration_s = float(duration_s)
        if not (0 < duration_s <= self.conf.max_force_s):
            raise CommandError("duration_s", f"duration_s lies in (0, {self.conf.max_force_s}] s (stream.max_force_s); "
                                             f"got {duration_s:g}")
        with self.lock:
            self._force = force
            self.force_steps = max(1, int(round(duration_s / self.sim.dt)))
            self.physics_steps = self.force_steps + int(round(2.0 / self.sim.dt))
            self.pushes += 1

    def _apply_force(self, force: np.ndarray) -> None:
        m = self.sim.model  # a scene's model is another one: the hand's body looked up once per model
        if self._body_of[0] is not m:
            self._body_of = (m, int(m.site_bodyid[m.site("hand").id]))
        self.sim.data.xfrc_applied[self._body_of[1], :3] = force

    # -- one control step ----------------------------------------------------------------------
    def step(self) -> dict[str, Any]:
        """Advance one control step under the newest command (or the watchdog's hold); return the
        state message after it."""
        with self.lock:
            p, self._pending = self._pending, None
            start = self._in_force
            if p is not None:
                start = start if p.from_row is None else p.from_row
                try:
                    cmd = validate_command(np.vstack([start, p.row]), self.sim.dt)
                except CommandError as e:
                    self.rejected, self.rejected_count = str(e), self.rejected_count + 1
                    p = None
                else:
                    self.since_fresh, self.holding, self.seq_applied, self.rejected = 0, False, p.seq, None
            if p is None:
                self.since_fresh += 1
                if self.since_fresh > self.conf.watchdog_steps:
                    # hold where it is: from the sensed state (clipped into the limits) to rest there
                    d = self.sim.data
                    q = np.clip(d.qpos[:N_J], _LIM[:, 0], _LIM[:, 1])
                    qd = np.clip(d.qvel[:N_J], -_VMAX, _VMAX)
                    cmd = np.vstack([np.r_[q, qd], np.r_[q, np.zeros(N_J)]]) if not self.holding else \
                        np.vstack([self._in_force, self._in_force])
                    self.holding = True
                else:  # a late command: keep its position, stop asking for speed
                    cmd = np.vstack([self._in_force, np.r_[self._in_force[:N_J], np.zeros(N_J)]])
            self.steps += 1
            d = self.sim.data
            self._apply_force(self._force if self.force_steps > 0 else np.zeros(3))
            stepped = self.physics_steps > 0
            self.force_steps, self.physics_steps = max(0, self.force_steps - 1), max(0, self.physics_steps - 1)
            if (not stepped and self.holding and np.max(np.abs(d.qvel[:N_J])) < REST_QD
                    and np.array_equal(cmd[0], cmd[1])):
                # at rest under the hold: stepping would not move it (the arm drifts < 1e-6 rad),
                # so time passes without physics, and batch executes and state queries between
                # streams see the arm exactly as they left it
                d.time += self.sim.dt
                s = self.sim.state()
                a = features.assemble(cmd[-1, :N_J], cmd[-1, N_J:], s.q, s.qd, s.hand_head)
                hand = s.hand
            else:
                ex = self.sim.execute(cmd, settle=False)
                a, hand = ex.samples[-1], ex.hand[-1]
            self._in_force = cmd[-1].copy()
            return dict(t=float(d.time), k=self.steps, q=a[features.Q].copy(), qd=a[features.QD].copy(),
                        hand=np.array(hand, np.float64), hand_head=a[features.VISION].copy(), a=np.array(a, np.float64),
                        cmd_seq=self.seq_applied, holding=self.holding, rejected=self.rejected,
                        rejected_count=self.rejected_count, pushes=self.pushes, force_steps=self.force_steps)
