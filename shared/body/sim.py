"""The simulation core: one MuJoCo arm that executes sampled command trajectories.

Pure library code (no Zenoh, no files); the sim service wraps it. Units: metres, radians,
seconds. Positions are in the chest frame unless named ``*_head`` (the head camera frame of
``arm.chest_to_head``).

A command trajectory ``cmd`` has shape (T, 10): rows [q_cmd (5), qd_cmd (5)] sampled every
``cfg.task.dt``. Between rows the command is a cubic Hermite spline, sent to the actuators every
``robot.control_substeps`` physics steps; the actuators give
tau = kp (q_cmd - q) + kv (qd_cmd - qd) (+ gravity compensation), clipped to the effort limit.

A scene (``shared.body.scene``, set with ``Sim(cfg, scene)`` or ``set_scene``) puts static
obstacles in the model; they push the arm as real ones would, and every execution reports the
arm-obstacle contacts (``Execution.contacts`` ...). Without a scene the model, the stepping and
the samples are exactly those of the arm alone (collision detection stays off).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from reach.shared.body import arm, features, robot
from reach.shared.body.scene import Scene
from reach.shared.config import Config
from reach.shared.errors import BadRequest

N_J = arm.N_ACTIVE
_LIM = arm.LIMITS[:N_J]
_VMAX = 2.0 * arm.VEL_LIMITS[:N_J]  # commands faster than twice the joint's limit are refused
_TOL = 1e-9  # rad: slack on the limits for round-off in callers' arithmetic
_HEAD_R, _HEAD_P = arm.head_rotation(), arm.HEAD_POS  # arm.chest_to_head, unrolled for the hot loop
_MAX_SCENES = 16  # scenes whose MjData a Sim keeps


def _elbow_wrist_ids(m: mujoco.MjModel) -> list[int]:
    """Body ids of the elbow (J3's body origin) and the wrist (J4's): the forearm capsule spans them.
    Looked up per model: a scene's model may number its bodies differently."""
    return [m.body("elbow_link").id, m.body("forearm_roll_link").id]


class CommandError(BadRequest):
    """A bad command, start or fk input. ``field`` names the argument (``cmd``, ``start``, ``q``)."""

    def __init__(self, field: str, message: str):
        super().__init__(message, field=field)

    def __str__(self) -> str:
        return f"{self.field}: {self.message}"


@dataclass
class SimState:
    """Time (s) since the last reset, joints J0..J4 (rad, rad/s), hand (m) in chest and head frames."""

    time: float
    q: np.ndarray  # (5,)
    qd: np.ndarray  # (5,)
    hand: np.ndarray  # (3,) chest frame
    hand_head: np.ndarray  # (3,) head camera frame
    elbow_wrist: np.ndarray | None = None  # (6,) elbow (J3) and wrist (J4) origins, head camera frame


@dataclass
class Execution:
    """The sampled motor-sensory trajectory of one executed command.

    samples (T, 23) a(t_k) in the ``shared.features`` layout; hand (T, 3) chest frame, m;
    elbow_wrist (T, 6) the elbow (J3) and wrist (J4) origins as the head camera sees them, m (the
    arm layout's extra vision, ae.vision = "arm");
    t (T,) s since the start of the execution (k * dt); final_q (5,) rad and final_hand (3,) m
    after the settle hold; wall_s the wall-clock time the execution took.

    Contacts with the scene's obstacles (all zero / empty without a scene), over the command and
    the settle hold: ``contacts`` the number of control steps (robot.control_substeps physics
    steps each) with an arm-obstacle contact; ``first_contact_s`` the time (s since the start)
    of the first physics step in contact, None if none; ``max_penetration_m`` the deepest
    penetration (m, >= 0); ``contact_links`` the names of the arm bodies that touched, in arm order.
    """

    samples: np.ndarray
    hand: np.ndarray
    t: np.ndarray
    final_q: np.ndarray
    final_hand: np.ndarray
    wall_s: float
    contacts: int = 0
    first_contact_s: float | None = None
    max_penetration_m: float = 0.0
    contact_links: tuple[str, ...] = field(default=())
    elbow_wrist: np.ndarray | None = None

    def contact_report(self) -> dict:
        """The contact fields as plain data (for a reply)."""
        return dict(contacts=self.contacts, first_contact_s=self.first_contact_s,
                    max_penetration_m=self.max_penetration_m, contact_links=list(self.contact_links))

    def as_dict(self) -> dict[str, np.ndarray | float]:
        """The execution as a message map (the sim service's execute reply)."""
        out = dict(samples=self.samples, hand=self.hand, t=self.t, final_q=self.final_q,
                   final_hand=self.final_hand, wall_s=float(self.wall_s))
        if self.elbow_wrist is not None:
            out["elbow_wrist"] = self.elbow_wrist
        return out


# ----------------------------------------------------------------------------- validation

def _deg(x: float) -> str:
    return f"{np.rad2deg(x):.2f} deg"


def _as_float_array(x: object, field: str) -> np.ndarray:
    """A real numeric array as float64; CommandError for anything else (str, object, complex, bool)."""
    try:
        a = np.asarray(x)
    except Exception as e:  # ragged lists and the like
        raise CommandError(field, f"not an array ({e})") from None
    if a.dtype.kind not in "fiu":
        raise CommandError(field, f"dtype must be a real number type, got {a.dtype}")
    return a.astype(np.float64, copy=False)


def _check_finite(a: np.ndarray, field: str, names: tuple[str, ...]) -> None:
    """Raise naming the first row and column that is NaN or inf."""
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        r, c = (int(idx[0]), int(idx[1])) if a.ndim == 2 else (None, int(idx[0]))
        where = f"row {r}, column {c} ({names[c]})" if r is not None else f"element {c} ({names[c]})"
        raise CommandError(field, f"{where} is {a[tuple(idx)]} (must be finite)")


def _check_limits(q: np.ndarray, field: str, what: str) -> None:
    """q (..., 5) within arm.LIMITS; the message names the joint, the value and the limit in degrees."""
    q2 = q.reshape(-1, N_J)
    for side, bad in (("below", q2 < _LIM[:, 0] - _TOL), ("above", q2 > _LIM[:, 1] + _TOL)):
        if bad.any():
            r, j = (int(v) for v in np.argwhere(bad)[0])
            lim = _LIM[j, 0] if side == "below" else _LIM[j, 1]
            row = f" at row {r}" if q.ndim == 2 else ""
            raise CommandError(field, f"{what} {arm.JOINTS[j]}{row} is {_deg(q2[r, j])}, {side} the limit "
                                      f"{_deg(lim)}")


def validate_command(cmd: object, dt: float) -> np.ndarray:
    """Check a command (T, 10) = [q_cmd (5), qd_cmd (5)] sampled every dt s; return it as float64.

    Refused: not 2-D with 10 columns and >= 2 rows, a non-real dtype, NaN/inf, positions outside
    arm.LIMITS, velocities (commanded, or implied by consecutive positions) above 2x VEL_LIMITS.
    """
    a = _as_float_array(cmd, "cmd")
    if a.ndim != 2 or a.shape[1] != 2 * N_J or a.shape[0] < 2:
        raise CommandError("cmd", f"shape must be (T >= 2, {2 * N_J}) = [q_cmd (5), qd_cmd (5)] per row, "
                                  f"got {a.shape}")
    _check_finite(a, "cmd", features.NAMES[: 2 * N_J])
    _check_limits(a[:, :N_J], "cmd", "q_cmd")
    for label, v, where in (("qd_cmd", a[:, N_J:], lambda r: f"at row {r}"),
                            ("velocity implied by q_cmd", np.diff(a[:, :N_J], axis=0) / dt,
                             lambda r: f"between rows {r} and {r + 1}")):
        bad = np.abs(v) > _VMAX
        if bad.any():
            r, j = (int(x) for x in np.argwhere(bad)[0])
            raise CommandError("cmd", f"{label} {arm.JOINTS[j]} {where(r)} is {_deg(v[r, j])}/s, above "
                                      f"2x the velocity limit ({_deg(_VMAX[j])}/s)")
    return a


def validate_q(q: object, field: str = "q", batch: bool = False) -> np.ndarray:
    """Check joint angles: (5,) or, with ``batch``, (K, 5) too; finite and within limits. Returns float64."""
    a = _as_float_array(q, field)
    ok = a.shape == (N_J,) or (batch and a.ndim == 2 and a.shape[1] == N_J and a.shape[0] >= 1)
    if not ok:
        want = f"({N_J},) or (K, {N_J})" if batch else f"({N_J},)"
        raise CommandError(field, f"shape must be {want} (joints J0..J4, rad), got {a.shape}")
    _check_finite(a, field, tuple(f"q_j{i}" for i in range(N_J)))
    _check_limits(a, field, "joint")
    return a


# ----------------------------------------------------------------------------- interpolation

def hermite(cmd: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Cubic Hermite interpolation of cmd (T, 10) at n evenly spaced ticks per interval.

    Returns (T - 1) * n rows [q (5), qd (5)] at times (k + i / n) dt, i = 0..n-1, for each
    interval k; the velocities are the spline's own derivative (equal to qd_cmd at the rows).
    """
    q0, v0 = cmd[:-1, None, :N_J], cmd[:-1, None, N_J:]
    q1, v1 = cmd[1:, None, :N_J], cmd[1:, None, N_J:]
    s = (np.arange(n) / n)[None, :, None]
    s2, s3 = s * s, s * s * s
    pos = ((2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * dt * v0
           + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * dt * v1)
    vel = ((6 * s2 - 6 * s) * q0 / dt + (3 * s2 - 4 * s + 1) * v0
           + (-6 * s2 + 6 * s) * q1 / dt + (3 * s2 - 2 * s) * v1)
    return np.concatenate([pos, vel], axis=-1).reshape(-1, 2 * N_J)


# ----------------------------------------------------------------------------- the sim

class _ContactWatch:
    """Accumulates the arm-obstacle contacts of one execution, physics step by physics step."""

    def __init__(self, link_of_geom: dict[int, int], t0: float, timestep: float):
        self.link_of_geom, self.t0, self.timestep = link_of_geom, t0, timestep
        self.steps = 0
        self.first: float | None = None
        self.depth = 0.0
        self.links: set[int] = set()

    def physics_step(self, d: mujoco.MjData) -> bool:
        """After one mj_step: record the contacts it found (at the start of that step). True if any."""
        if d.ncon == 0:
            return False
        if self.first is None:
            self.first = float(d.time - self.timestep - self.t0)
        c = d.contact
        self.depth = max(self.depth, float(-c.dist[: d.ncon].min()))
        for g1, g2 in zip(c.geom1[: d.ncon], c.geom2[: d.ncon]):
            self.links.add(self.link_of_geom.get(int(g1), self.link_of_geom.get(int(g2), -1)))
        return True

    def control_step(self, m: mujoco.MjModel, d: mujoco.MjData, nstep: int) -> None:
        """nstep physics steps, one at a time (same result as mj_step(nstep=...)), as one control step."""
        touched = False
        for _ in range(nstep):
            mujoco.mj_step(m, d)
            touched |= self.physics_step(d)
        self.steps += touched


class Sim:
    """One MjModel/MjData pair (per scene). Not thread-safe: one caller at a time."""

    def __init__(self, cfg: Config, scene: Scene | None = None):
        self.cfg = cfg
        self.dt = float(cfg.task.dt)
        self.scene: Scene | None = None
        self.model = robot.load_model(cfg.robot)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)  # fk only: never disturbs self.data
        self._link_of_geom: dict[int, int] = {}
        # (model, data, scratch) per scene seen, the arm alone under None: a switch back costs nothing
        self._per_scene: dict[Scene | None, tuple[mujoco.MjModel, mujoco.MjData, mujoco.MjData]] = {
            None: (self.model, self.data, self._scratch)}
        self.substeps = int(cfg.robot.control_substeps)
        ctrl_dt = cfg.robot.timestep * self.substeps
        ratio = self.dt / ctrl_dt
        if self.substeps < 1 or abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f"task.dt ({self.dt} s) must be a whole multiple of robot.timestep x "
                             f"control_substeps ({ctrl_dt} s)")
        self.ticks_per_sample = int(round(ratio))  # control updates per sample interval
        self.settle_ticks = int(round(cfg.robot.settle_s / ctrl_dt))
        m = self.model
        self._hand = m.site("hand").id
        # The hot paths index qpos[:5], qvel[:5] and ctrl[:10] directly: make sure that holds.
        qadr = [m.jnt_qposadr[m.joint(j).id] for j in arm.JOINTS]
        vadr = [m.jnt_dofadr[m.joint(j).id] for j in arm.JOINTS]
        if not (qadr == vadr == list(range(len(arm.JOINTS))) and m.nq == m.nv == len(arm.JOINTS)
                and [m.actuator(i).name for i in range(m.nu)] == list(robot.ACTUATORS)):
            raise RuntimeError("robot model layout changed: qpos or actuator order is not as expected")
        self.reset()
        if scene:
            self.set_scene(scene)

    def set_scene(self, scene: Scene | None) -> None:
        """Put the sim in ``scene`` (None or empty: the arm alone), keeping the arm's state.

        A scene's model is compiled once (robot.shared_model, shared by all Sims) and kept here with
        its MjData, so a switch to a scene seen before costs a state copy and a forward pass.
        """
        if scene is not None and not isinstance(scene, Scene):
            raise TypeError(f"scene must be a Scene or None, got {type(scene).__name__}")
        scene = scene if scene else None
        if scene == self.scene:
            return
        if scene not in self._per_scene:
            if len(self._per_scene) > _MAX_SCENES:  # a client placing obstacles anew every call
                for k in [k for k in self._per_scene if k is not None and k != self.scene]:
                    del self._per_scene[k]
            model = robot.shared_model(self.cfg.robot, scene)
            self._per_scene[scene] = (model, mujoco.MjData(model), mujoco.MjData(model))
        model, data, scratch = self._per_scene[scene]
        old = self.data
        data.time = old.time
        data.qpos[:], data.qvel[:], data.ctrl[:] = old.qpos, old.qvel, old.ctrl
        data.qacc_warmstart[:] = old.qacc_warmstart
        mujoco.mj_forward(model, data)
        self.model, self.data, self._scratch, self.scene = model, data, scratch, scene
        self._link_of_geom = {} if scene is None else {
            model.geom(g).id: int(model.geom_bodyid[model.geom(g).id]) for g in robot.ARM_GEOMS}

    # -- state

    def reset(self, q: np.ndarray | None = None) -> SimState:
        """Put J0..J4 at q (rad; None: zeros clipped into the limits), wrist 0, at rest, time 0."""
        q = np.clip(np.zeros(N_J), _LIM[:, 0], _LIM[:, 1]) if q is None else validate_q(q, "start")
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:N_J] = q
        d.ctrl[:] = 0.0
        d.ctrl[:N_J] = q  # position servos hold q, velocity servos ask for 0, wrist at 0
        mujoco.mj_forward(self.model, d)
        return self.state()

    def _hand_xpos(self) -> np.ndarray:
        """Hand site (3,) of self.data; the caller has run kinematics for the current qpos."""
        return self.data.site_xpos[self._hand].copy()

    def state(self) -> SimState:
        """The current state (kinematics refreshed, so it is right right after mj_step too)."""
        mujoco.mj_kinematics(self.model, self.data)
        hand = self._hand_xpos()
        ew = ((self.data.xpos[_elbow_wrist_ids(self.model)] - _HEAD_P) @ _HEAD_R).reshape(6)
        return SimState(time=float(self.data.time), q=self.data.qpos[:N_J].copy(),
                        qd=self.data.qvel[:N_J].copy(), hand=hand, hand_head=arm.chest_to_head(hand), elbow_wrist=ew)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Hand positions (K, 3) m, chest frame, for q (5,) or (K, 5) rad (wrist 0). Uses scratch data."""
        q = validate_q(q, "q", batch=True).reshape(-1, N_J)
        m, d = self.model, self._scratch
        out = np.empty((len(q), 3))
        d.qpos[:] = 0.0
        for k, qk in enumerate(q):
            d.qpos[:N_J] = qk
            mujoco.mj_kinematics(m, d)
            out[k] = d.site_xpos[self._hand]
        return out

    # -- execution

    def execute_in(self, scene: Scene | None, cmd: np.ndarray, start: np.ndarray | None = None,
                   on_sample: Callable[[int, np.ndarray], None] | None = None) -> Execution:
        """``execute`` in ``scene`` for that execution only: the sim's own scene is back afterwards,
        whatever happens (a request's obstacles, as the sim service and the evaluator run them)."""
        own = self.scene
        self.set_scene(scene)
        try:
            return self.execute(cmd, start=start, on_sample=on_sample)
        finally:
            self.set_scene(own)

    def execute(self, cmd: np.ndarray, start: np.ndarray | None = None,
                on_sample: Callable[[int, np.ndarray], None] | None = None, settle: bool = True) -> Execution:
        """Run cmd (T, 10) sampled every cfg.task.dt; return the sampled trajectory.

        With ``start`` (5,) the sim is reset there first, else it continues from its current
        state. Row k of the result is a(t_k) at t_k = k dt after the start (row 0: the state at
        the start); ``on_sample(k, a_k)`` is called as each sample is taken. After the last
        sample the last position command is held at zero velocity for robot.settle_s, and the
        final state is reported. Bad input raises CommandError and leaves the sim as it was
        (an exception from on_sample stops the execution where it is). ``settle=False`` leaves out
        the hold: the arm keeps moving as the last row asked (a streamed or closed-loop caller
        continues it with the next command), and the final state is the last sample's.

        Without ``start``, cmd[0] should match the current pose: the servos are not ramped.
        """
        cmd = validate_command(cmd, self.dt)
        if start is not None:
            start = validate_q(start, "start")
        t_wall = time.perf_counter()
        if start is not None:
            self.reset(start)
        m, d, n = self.model, self.data, self.ticks_per_sample
        T = len(cmd)
        ctrl = hermite(cmd, self.dt, n)  # ((T-1) n, 10), the whole command precomputed
        q, qd = np.empty((T, N_J)), np.empty((T, N_J))
        hand, hand_head, ew = np.empty((T, 3)), np.empty((T, 3)), np.empty((T, 2, 3))
        ew_ids = _elbow_wrist_ids(m)
        t = np.empty(T)
        t0 = d.time
        ctrl_view = d.ctrl[: 2 * N_J]  # a view: assigning into it sets the first 10 actuators
        # With a scene, step one physics step at a time to see every contact; without one the
        # stepping is the arm-alone code path, unchanged.
        watch = _ContactWatch(self._link_of_geom, t0, m.opt.timestep) if self.scene is not None else None
        for k in range(T):
            mujoco.mj_kinematics(m, d)  # after mj_step, site positions are those before the step
            hand[k] = d.site_xpos[self._hand]
            # row by row, so the streamed a_k and the returned samples agree to the bit
            hand_head[k] = (hand[k] - _HEAD_P) @ _HEAD_R  # = arm.chest_to_head(hand[k])
            ew[k] = (d.xpos[ew_ids] - _HEAD_P) @ _HEAD_R
            q[k], qd[k] = d.qpos[:N_J], d.qvel[:N_J]
            t[k] = d.time - t0
            if on_sample is not None:
                on_sample(k, features.assemble(cmd[k, :N_J], cmd[k, N_J:], q[k], qd[k], hand_head[k]))
            if k == T - 1:
                break
            for row in ctrl[k * n:(k + 1) * n]:
                ctrl_view[:] = row
                if watch is None:
                    mujoco.mj_step(m, d, nstep=self.substeps)
                else:
                    watch.control_step(m, d, self.substeps)
        samples = features.assemble(cmd[:, :N_J], cmd[:, N_J:], q, qd, hand_head)
        # Settle: hold the last position, zero velocity.
        ctrl_view[:N_J] = cmd[-1, :N_J]
        ctrl_view[N_J:] = 0.0
        if self.settle_ticks and settle:
            if watch is None:
                mujoco.mj_step(m, d, nstep=self.settle_ticks * self.substeps)
            else:
                for _ in range(self.settle_ticks):
                    watch.control_step(m, d, self.substeps)
        mujoco.mj_kinematics(m, d)
        ex = Execution(samples=samples, hand=hand, t=t, final_q=d.qpos[:N_J].copy(),
                       final_hand=self._hand_xpos(), wall_s=time.perf_counter() - t_wall,
                       elbow_wrist=ew.reshape(T, 6))
        if watch is not None:
            ex.contacts, ex.first_contact_s, ex.max_penetration_m = watch.steps, watch.first, watch.depth
            ex.contact_links = tuple(m.body(b).name for b in sorted(watch.links) if b >= 0)
            ex.wall_s = time.perf_counter() - t_wall
        return ex
