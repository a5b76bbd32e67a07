"""The MuJoCo arm (shared/body/robot.py) and the simulation core (shared/body/sim.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from reach.shared.body import arm, features, kinematics, robot
from reach.shared.config import Config, RobotConf
from reach.shared.body.sim import CommandError, Execution, Sim, hermite, validate_command

N_J = arm.N_ACTIVE
Q_A = np.array([0.3, -0.3, 0.2, 0.8, 0.3])
Q_B = np.array([0.9, -0.6, -0.2, 1.4, 0.6])


def min_jerk(q0: np.ndarray, q1: np.ndarray, duration: float, dt: float) -> np.ndarray:
    """Minimum-jerk command (T, 10) = [q, qd] from q0 to q1 (rad) over duration s, sampled every dt."""
    t = np.arange(0.0, duration + 1e-9, dt)
    s = t / duration
    pos = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    vel = (q1 - q0) * ((30 * s**2 - 60 * s**3 + 30 * s**4) / duration)[:, None]
    return np.hstack([pos, vel])


@pytest.fixture(scope="module")
def cfg() -> Config:
    return Config()


@pytest.fixture(scope="module")
def sim(cfg: Config) -> Sim:
    return Sim(cfg)


@pytest.fixture(scope="module")
def reach_cmd(cfg: Config) -> np.ndarray:
    return min_jerk(Q_A, Q_B, 2.0, cfg.task.dt)


# ----------------------------------------------------------------------------- (a) the model

def test_mjcf_compiles_with_named_elements() -> None:
    m = robot.load_model(RobotConf())
    for j in arm.JOINTS:
        jid = m.joint(j).id
        assert m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.jnt_limited[jid]
    np.testing.assert_allclose(m.jnt_range, arm.LIMITS)
    np.testing.assert_allclose(m.jnt_axis, arm.AXES)
    assert m.site("hand").id >= 0 and m.site("head").id >= 0
    assert m.camera("head_cam").id >= 0
    assert m.body_mocapid[m.body("target").id] >= 0
    assert [m.actuator(i).name for i in range(m.nu)] == list(robot.ACTUATORS)
    assert m.nu == 2 * N_J + 2
    # gains: force = kp (q_cmd - q) for position, kv (qd_cmd - qd) for velocity actuators
    rc = RobotConf()
    np.testing.assert_allclose(m.actuator_gainprm[:N_J, 0], rc.kp)
    np.testing.assert_allclose(m.actuator_gainprm[N_J:2 * N_J, 0], rc.kv)
    np.testing.assert_allclose(m.actuator_gainprm[2 * N_J:, 0], rc.wrist_kp)
    np.testing.assert_allclose(m.actuator_forcerange[:, 1], np.r_[arm.EFFORT[:N_J], arm.EFFORT[:N_J], arm.EFFORT[N_J:]])
    np.testing.assert_allclose(m.jnt_actfrcrange[:, 1], arm.EFFORT)
    assert m.jnt_actgravcomp.all()  # gravity compensation counts against the effort limit
    assert m.opt.timestep == rc.timestep
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # masses: the 7 links plus the hand payload, all gravity-compensated
    arm_bodies = [m.body(n).id for n in ("shoulder_pitch_link", "shoulder_roll_link", "upper_arm_roll_link",
                                          "elbow_link", "forearm_roll_link", "wrist_pitch_link",
                                          "wrist_yaw_link", "palm")]
    np.testing.assert_allclose(m.body_mass[arm_bodies], np.r_[arm.MASSES, arm.HAND_MASS])
    np.testing.assert_allclose(m.body_gravcomp[arm_bodies], 1.0)
    # nothing collides
    assert not m.geom_contype.any() and not m.geom_conaffinity.any()


def test_head_camera_and_site_pose() -> None:
    m = robot.load_model(RobotConf())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    R = arm.head_rotation()
    np.testing.assert_allclose(d.site("head").xpos, arm.HEAD_POS, atol=1e-12)
    np.testing.assert_allclose(d.site("head").xmat.reshape(3, 3), R, atol=1e-12)
    cam = d.cam("head_cam")
    np.testing.assert_allclose(cam.xpos, arm.HEAD_POS, atol=1e-12)
    cam_R = cam.xmat.reshape(3, 3)
    np.testing.assert_allclose(-cam_R[:, 2], R[:, 0], atol=1e-12)  # looks along the head's +x
    np.testing.assert_allclose(cam_R[:, 1], R[:, 2], atol=1e-12)  # image up = head z
    assert R[2, 0] < 0  # pitched down


# ----------------------------------------------------------------------------- (b) kinematics

def test_hand_matches_independent_fk(sim: Sim) -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.LIMITS[:N_J, 0], arm.LIMITS[:N_J, 1], size=(50, N_J))
    expected = kinematics.fk_hand(q)  # numpy chain from the facts, no MuJoCo
    np.testing.assert_allclose(sim.fk(q), expected, atol=1e-6)
    # the running data's hand site agrees too
    for qk, ek in zip(q[:5], expected[:5]):
        st = sim.reset(qk)
        np.testing.assert_allclose(st.hand, ek, atol=1e-6)
        np.testing.assert_allclose(st.hand_head, arm.chest_to_head(ek), atol=1e-6)
    assert sim.fk(q[0]).shape == (1, 3)


# ----------------------------------------------------------------------------- (c) tracking

def test_min_jerk_reach_tracks(sim: Sim, cfg: Config, reach_cmd: np.ndarray) -> None:
    ex = sim.execute(reach_cmd, start=Q_A)
    assert isinstance(ex, Execution)
    T = len(reach_cmd)
    assert ex.samples.shape == (T, features.DIM) and ex.hand.shape == (T, 3) and ex.t.shape == (T,)
    np.testing.assert_allclose(ex.t, np.arange(T) * cfg.task.dt, atol=1e-9)
    np.testing.assert_array_equal(ex.samples[:, features.MOTOR], reach_cmd)
    np.testing.assert_allclose(ex.samples[0, features.Q], Q_A)  # row 0: the state at the start
    err = np.abs(ex.samples[:, features.Q] - reach_cmd[:, :N_J]).max()
    assert err < 0.02, f"max joint tracking error {err:.4f} rad"
    np.testing.assert_allclose(ex.samples[:, features.VISION], arm.chest_to_head(ex.hand), atol=1e-12)
    # the wrist servo yields ~1 mrad to the arm's accelerations: the seen hand is within 1 mm of
    # the wrist-at-0 kinematics of the measured joints
    np.testing.assert_allclose(ex.hand, kinematics.fk_hand(ex.samples[:, features.Q]), atol=1e-3)
    final_err = np.linalg.norm(ex.final_hand - kinematics.fk_hand(Q_B))
    assert final_err < 0.005, f"final hand error {final_err * 1000:.2f} mm"
    np.testing.assert_allclose(ex.final_q, sim.state().q)


def test_on_sample_streams_every_sample(sim: Sim, reach_cmd: np.ndarray) -> None:
    got: list[tuple[int, np.ndarray]] = []
    ex = sim.execute(reach_cmd, start=Q_A, on_sample=lambda k, a: got.append((k, a)))
    assert [k for k, _ in got] == list(range(len(reach_cmd)))
    np.testing.assert_array_equal(np.stack([a for _, a in got]), ex.samples)


def test_execute_continues_from_current_state(sim: Sim, cfg: Config, reach_cmd: np.ndarray) -> None:
    sim.execute(reach_cmd, start=Q_A)
    t_before = sim.state().time
    back = min_jerk(Q_B, Q_A, 2.0, cfg.task.dt)
    ex = sim.execute(back)  # no start: continue where the last one settled
    np.testing.assert_allclose(ex.samples[0, features.Q], Q_B, atol=1e-4)
    assert sim.state().time == pytest.approx(t_before + 2.0 + cfg.robot.settle_s)
    assert np.abs(ex.final_q - Q_A).max() < 1e-3


def test_hermite_interpolates_rows_and_derivative() -> None:
    cmd = min_jerk(Q_A, Q_B, 1.0, 0.05)
    n = 5
    h = hermite(cmd, 0.05, n)
    assert h.shape == ((len(cmd) - 1) * n, 2 * N_J)
    np.testing.assert_allclose(h[::n], cmd[:-1], atol=1e-12)  # passes through the rows
    # the velocity columns are the derivative of the position columns (central differences)
    fd = (h[2:, :N_J] - h[:-2, :N_J]) / (2 * 0.05 / n)
    np.testing.assert_allclose(fd, h[1:-1, N_J:], atol=2e-3)


# ----------------------------------------------------------------------------- (d) gravity

def _hold(model: mujoco.MjModel, q: np.ndarray, seconds: float) -> float:
    """Max joint drift (rad) holding q with ctrl = [q, 0] for ``seconds``."""
    d = mujoco.MjData(model)
    d.qpos[:N_J] = q
    d.ctrl[:N_J] = q
    mujoco.mj_forward(model, d)
    drift = 0.0
    for _ in range(int(seconds / model.opt.timestep / 10)):
        mujoco.mj_step(model, d, nstep=10)
        drift = max(drift, np.abs(d.qpos[:N_J] - q).max())
    return drift


def test_gravity_on_and_hold_pose(sim: Sim) -> None:
    m = sim.model
    assert m.opt.gravity[2] == pytest.approx(-9.81)
    assert not (m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    q = np.array([1.2, -0.4, 0.3, 0.6, 0.2])  # arm forward and out: a large gravity load
    assert _hold(m, q, 2.0) < 1e-3
    # the same via the Sim API: a hold command keeps the arm still
    cmd = np.tile(np.r_[q, np.zeros(N_J)], (41, 1))
    ex = sim.execute(cmd, start=q)
    assert np.abs(ex.samples[:, features.Q] - q).max() < 1e-3
    # gravity is real: without the compensation the same servos sag by far more than 1 mrad
    bare = robot.load_model(RobotConf())
    bare.body_gravcomp[:] = 0.0
    assert _hold(bare, q, 1.0) > 5e-3


# ----------------------------------------------------------------------------- (e) bad input

@pytest.fixture(scope="module")
def good_reference(cfg: Config, reach_cmd: np.ndarray) -> Execution:
    return Sim(cfg).execute(reach_cmd, start=Q_A)


def _bad_cmds(reach_cmd: np.ndarray) -> list[tuple[str, object, list[str]]]:
    nan = reach_cmd.copy()
    nan[3, 2] = np.nan
    inf = reach_cmd.copy()
    inf[5, 7] = np.inf
    out_of_limits = reach_cmd.copy()
    out_of_limits[10, 1] = np.deg2rad(30.0)  # J1 upper limit is 24 deg
    too_fast = reach_cmd.copy()
    too_fast[4, N_J + 0] = 3.0 * arm.VEL_LIMITS[0]
    jump = reach_cmd.copy()
    jump[20:, 3] = jump[20:, 3] - 0.3  # 0.3 rad in 50 ms = 6 rad/s on the elbow
    return [
        ("nan", nan, ["row 3", "column 2", "nan"]),
        ("inf", inf, ["row 5", "column 7", "inf"]),
        ("9 columns", reach_cmd[:, :9], ["shape", "(41, 9)"]),
        ("1-D", reach_cmd[0], ["shape"]),
        ("one row", reach_cmd[:1], ["shape", "(1, 10)"]),
        ("strings", np.full((5, 10), "x"), ["dtype"]),
        ("ragged", [[0.0] * 10, [0.0] * 9], ["cmd"]),
        ("out of limits", out_of_limits, ["j1_shoulder_roll", "row 10", "30.00 deg", "24.00 deg", "above"]),
        ("too fast", too_fast, ["qd_cmd", "j0_shoulder_pitch", "row 4", "velocity limit"]),
        ("position jump", jump, ["velocity implied", "j3_elbow", "between rows 19 and 20"]),
    ]


def test_bad_commands_are_refused_and_sim_survives(sim: Sim, reach_cmd: np.ndarray,
                                                    good_reference: Execution) -> None:
    for label, bad, words in _bad_cmds(reach_cmd):
        with pytest.raises(CommandError) as e:
            sim.execute(bad, start=Q_A)
        msg = str(e.value).lower()
        assert e.value.field == "cmd", label
        assert isinstance(e.value, ValueError)
        for w in words:
            assert w.lower() in msg, f"{label}: {w!r} not in {msg!r}"
    ex = sim.execute(reach_cmd, start=Q_A)
    np.testing.assert_array_equal(ex.samples, good_reference.samples)


@pytest.mark.parametrize("start, words", [
    (np.zeros(4), ["shape", "(4,)"]),
    (np.array([0.1, np.nan, 0.0, 0.5, 0.0]), ["nan", "element 1"]),
    (np.array([0.1, 0.0, 0.0, -0.5, 0.0]), ["j3_elbow", "below", "-28.65 deg", "-0.28 deg"]),
    ("abc", ["dtype"]),
])
def test_bad_start_refused(sim: Sim, reach_cmd: np.ndarray, good_reference: Execution,
                           start: object, words: list[str]) -> None:
    before = sim.state()
    with pytest.raises(CommandError) as e:
        sim.execute(reach_cmd, start=start)
    assert e.value.field == "start"
    for w in words:
        assert w.lower() in str(e.value).lower()
    after = sim.state()  # nothing moved
    assert after.time == before.time
    np.testing.assert_array_equal(after.q, before.q)
    with pytest.raises(CommandError):
        sim.reset(start)
    np.testing.assert_array_equal(sim.execute(reach_cmd, start=Q_A).samples, good_reference.samples)


def test_bad_fk_input(sim: Sim) -> None:
    for bad in (np.zeros((3, 4)), np.zeros((2, 2, 5)), np.full(5, np.inf), np.array([3.0, 0, 0, 0, 0]) * 2):
        with pytest.raises(CommandError) as e:
            sim.fk(bad)
        assert e.value.field == "q"


def test_validate_command_returns_float64() -> None:
    cmd = np.zeros((3, 10), dtype=np.int32)
    out = validate_command(cmd, 0.05)
    assert out.dtype == np.float64 and out.shape == (3, 10)


# ----------------------------------------------------------------------------- (f), (g)

def test_fk_does_not_disturb_state(cfg: Config, reach_cmd: np.ndarray) -> None:
    back = min_jerk(Q_B, Q_A, 2.0, cfg.task.dt)
    plain = Sim(cfg)
    plain.execute(reach_cmd, start=Q_A)
    ref = plain.execute(back)

    s = Sim(cfg)
    s.execute(reach_cmd, start=Q_A)
    qpos, qvel, ctrl, t = s.data.qpos.copy(), s.data.qvel.copy(), s.data.ctrl.copy(), s.data.time
    s.fk(np.random.default_rng(1).uniform(arm.LIMITS[:N_J, 0], arm.LIMITS[:N_J, 1], size=(20, N_J)))
    np.testing.assert_array_equal(s.data.qpos, qpos)
    np.testing.assert_array_equal(s.data.qvel, qvel)
    np.testing.assert_array_equal(s.data.ctrl, ctrl)
    assert s.data.time == t
    ex = s.execute(back)
    np.testing.assert_array_equal(ex.samples, ref.samples)


def test_execute_is_deterministic(sim: Sim, reach_cmd: np.ndarray) -> None:
    a = sim.execute(reach_cmd, start=Q_A)
    b = sim.execute(reach_cmd, start=Q_A)
    np.testing.assert_array_equal(a.samples, b.samples)
    np.testing.assert_array_equal(a.final_hand, b.final_hand)
    c = Sim(Config()).execute(reach_cmd, start=Q_A)  # a fresh sim too
    np.testing.assert_array_equal(a.samples, c.samples)


def test_reset_default_is_zero_within_limits(sim: Sim) -> None:
    st = sim.reset()
    np.testing.assert_array_equal(st.q, np.clip(np.zeros(N_J), arm.LIMITS[:N_J, 0], arm.LIMITS[:N_J, 1]))
    assert st.time == 0.0 and not st.qd.any()
    np.testing.assert_allclose(st.hand, kinematics.fk_hand(st.q), atol=1e-9)
