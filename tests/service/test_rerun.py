"""rerun recordings: the planner service's plan logging read back from the .rrd, nothing at all
with RERUN=off, the evaluator's per-test entities, and the supervised proxy's program block."""

from __future__ import annotations

import numpy as np
import pytest

from reach.services.babbler.run import RunParams, run_local
from reach.services.common import store, supervise, viz
from reach.services.common.store import DatasetStore
from reach.shared.babbling import babble, task
from reach.shared import config
from reach.shared.wire import keys

TINY = ["ae.max_updates=300"]


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """A stored tiny model: 60 babbled episodes from the eight starts, a 300-update autoencoder."""
    from reach.shared.learning.learn import learn
    home = tmp_path_factory.mktemp("rerun") / "home"
    cfg = config.load(None, TINY)
    p = RunParams("train", 60, 8, cfg.babble.seed)
    run_local(cfg, home, p)
    store.save_model(home, learn(DatasetStore(home, p.name()).load(), cfg))
    return home


def planner_service(monkeypatch, home):
    """The planner service's handlers without Zenoh: sim calls go to an in-process Sim."""
    from reach.services.planner.service import PlannerService
    from reach.shared.body.sim import Sim
    cfg = config.load(None, TINY)
    sim = Sim(cfg)

    class InProcessSim:  # the planner's port
        session = None

        def publish(self, key, msg, reliable=True):
            pass

        def call(self, key, msg=None, timeout=None):
            assert key == keys.sim(0, "execute"), key
            ex = sim.execute(np.asarray(msg["cmd"]), start=np.asarray(msg["start"]))
            return dict(hand=ex.hand, final_hand=ex.final_hand)

        def alive(self, timeout=1.0):
            return []

    monkeypatch.setenv("REACH_HOME", str(home))
    svc = PlannerService(cfg, InProcessSim())
    plan = svc.handlers()[keys.PLANNER_PLAN][1]
    return svc, plan, cfg


def read_rrd(path) -> dict[str, dict]:
    """entity -> {rows, instances (points per row), timelines, columns}."""
    import rerun as rr
    out: dict[str, dict] = {}
    for ch in rr.chunk.RrdReader(str(path)).stream().to_chunks():
        rb = ch.to_record_batch()
        e = out.setdefault(str(ch.entity_path), dict(rows=0, instances=[], timelines=set(), columns=set()))
        e["rows"] += ch.num_rows
        e["timelines"] |= set(ch.timeline_names)
        names = [f.name for f in rb.schema]
        e["columns"] |= set(names)
        for n in names:  # points per row (a line strip row: the points of its strips)
            if n.endswith(":positions"):
                e["instances"] += [len(v or []) for v in rb.column(names.index(n)).to_pylist()]
            elif n.endswith(":strips"):
                e["instances"] += [sum(len(s) for s in v or []) for v in rb.column(names.index(n)).to_pylist()]
    return out


def test_planner_logs_beta_paths_goal_and_target(home, tmp_path, monkeypatch):
    monkeypatch.setenv("REACH_RERUN_DIR", str(tmp_path / "rrd"))
    monkeypatch.delenv("REACH_RERUN_PROXY", raising=False)
    monkeypatch.delenv("RERUN", raising=False)
    svc, plan, cfg = planner_service(monkeypatch, home)
    q0 = babble.start_poses(cfg, 8)[3]
    target = task.arc_point(cfg, 30.0)
    outs = [plan({"goal": {"target": target}, "start": {"joints": q0}, "execute": True}),
            plan({"goal": {"target": target}, "start": {"joints": q0}, "params": {"mode": "faithful"}})]
    svc.close()
    rrds = list((tmp_path / "rrd").glob("planner-*.rrd"))
    assert len(rrds) == 1
    ents = read_rrd(rrds[0])
    for e in ("/world/map/beta", "/world/hand/planned", "/world/goal/region", "/world/target",
              "/world/hand/executed", "/world/map/path"):
        assert e in ents, (e, sorted(ents))
    beta = ents["/world/map/beta"]
    n_conn = len(store.load_model(home).connected)
    # both plans' frames, at most PLAN_FRAMES each, each at most PLAN_POINTS neurons of the map
    assert 2 < beta["rows"] <= 2 * viz.PLAN_FRAMES
    assert all(0 < k <= min(viz.PLAN_POINTS, n_conn) for k in beta["instances"])
    assert max(beta["instances"]) > 10
    assert {"plan", "plan_step", "plan_frame"} <= beta["timelines"]
    assert any("beta" in c for c in beta["columns"]) and "Points3D:colors" in beta["columns"]
    # one planned path, goal region and target per plan; the executed path of the executed one
    assert ents["/world/hand/planned"]["rows"] == 2 and ents["/world/target"]["rows"] == 2
    assert ents["/world/hand/planned"]["instances"] == [len(o["predicted_hand"]) for o in outs]
    assert ents["/world/goal/region"]["instances"] == [outs[0]["n_goal_neurons"], outs[1]["n_goal_neurons"]]
    assert ents["/world/hand/executed"]["rows"] == 1
    assert ents["/world/hand/executed"]["instances"] == [len(outs[0]["executed_hand"])]
    assert ents["/world/map/path"]["instances"] == [len(o["neurons"]) for o in outs]


def test_beta_frames_subsample_and_keep_the_last_step():
    rng = np.random.default_rng(0)
    connected = np.sort(rng.choice(100_000, 50_000, replace=False))
    trace = [(w, connected[w * 1000:(w + 1) * 1000], np.full(1000, 1 - w / 101)) for w in range(50)]
    frames = viz._beta_frames(trace, connected, True, 10, 5000)
    assert len(frames) == 10 and frames[0][0] == 0 and frames[-1][0] == 49
    sizes = [len(f[1]) for f in frames]
    assert sizes == sorted(sizes) and sizes[0] == 1000 and max(sizes) <= 5000
    assert all(0 <= f[2].min() and f[2].max() <= 1 for f in frames)
    # the same neurons from frame to frame: a later frame holds most of an earlier one's
    assert len(np.intersect1d(frames[-2][1], frames[-1][1])) > 0.8 * len(frames[-2][1])
    # faithful traces: each step the whole (possibly diverged) beta, never a non-finite point
    ftrace = [(s, connected[:3000], np.r_[np.full(2999, 10.0 ** -s), np.inf]) for s in range(5)]
    ff = viz._beta_frames(ftrace, connected, False, 40, 1000)
    assert len(ff) == 5 and all(len(f[1]) <= 1000 and np.isfinite(f[3]).all() for f in ff)


def test_rerun_off_writes_nothing_and_plans_without_recording(home, tmp_path, monkeypatch):
    from reach.shared.planning.reach_planner import ReachPlanner
    monkeypatch.setenv("REACH_RERUN_DIR", str(tmp_path / "rrd"))
    monkeypatch.setenv("RERUN", "off")
    records = []
    orig = ReachPlanner.plan
    monkeypatch.setattr(ReachPlanner, "plan", lambda self, *a, **k: records.append(k.get("record")) or orig(self, *a, **k))
    svc, plan, cfg = planner_service(monkeypatch, home)
    q0 = babble.start_poses(cfg, 8)[3]
    plan({"goal": {"target": task.arc_point(cfg, 30.0)}, "start": {"joints": q0}})
    svc.close()
    assert records == [False]
    assert viz.Recorder.from_env("x") is None
    assert not (tmp_path / "rrd").exists()
    monkeypatch.delenv("RERUN")
    monkeypatch.delenv("REACH_RERUN_DIR")
    monkeypatch.delenv("REACH_RERUN_PROXY", raising=False)
    assert viz.Recorder.from_env("x") is None  # neither variable: no recorder either


def test_absent_proxy_never_blocks(tmp_path):
    import time
    from conftest import free_port
    t0 = time.monotonic()
    rec = viz.Recorder("x", tmp_path / "x.rrd", viz.proxy_url(free_port()))
    rec.point("world/target", np.zeros(3), (255, 0, 0, 255))
    rec.close()
    assert rec.proxy is None and time.monotonic() - t0 < 2.0 and (tmp_path / "x.rrd").stat().st_size > 0


def test_proxy_program_rendered_for_the_services(tmp_path, monkeypatch):
    monkeypatch.delenv("RERUN", raising=False)
    monkeypatch.delenv("REACH_RERUN_PROXY", raising=False)
    from conftest import free_port
    monkeypatch.setenv("REACH_RERUN_PORT", str(free_port()))
    exe = viz.rerun_binary()
    if exe is None:
        pytest.skip("no rerun binary")
    assert exe.endswith("rerun_cli/rerun") and "/bin/rerun" not in exe  # the binary, not the wrapper
    cfg = config.load(None)
    home = tmp_path / "home"
    text = supervise.render(cfg, home, sims=1, services=("planner",)).read_text()
    blocks = {b.split("]", 1)[0]: b for b in text.split("[program:")[1:]}
    assert f"command={exe} --serve-grpc --bind 127.0.0.1 --port {viz.proxy_port()}" in blocks["rerun-proxy"]
    assert "XDG_CONFIG_HOME" in blocks["rerun-proxy"]
    for name in ("planner", "sim-0"):
        assert f'REACH_RERUN_PROXY="{viz.proxy_url()}"' in blocks[name]
    assert ("rerun-proxy", "0") not in supervise.expected(home)  # no liveliness to wait for
    import json
    conf = json.loads((home / "rerun" / "config" / "rerun" / "analytics.json").read_text())
    assert conf["analytics_enabled"] is False
    # no binary, RERUN=off, or the port taken: no proxy and the services are told of none
    for case in ("no binary", "off", "taken"):
        with monkeypatch.context() as mp:
            if case == "no binary":
                mp.setattr(viz, "rerun_binary", lambda: None)
            elif case == "off":
                mp.setenv("RERUN", "off")
            else:
                mp.setattr(viz, "proxy_reachable", lambda url, timeout=0.3: True)
            text = supervise.render(cfg, home, sims=1, services=("planner",)).read_text()
            assert "rerun-proxy" not in text and "REACH_RERUN_PROXY" not in text, case


def test_up_runs_the_proxy_and_down_stops_it(tmp_path):
    """The supervised proxy listens on loopback, the services come up beside it, down stops it."""
    import os
    import subprocess
    import sys
    import time
    from conftest import REPO, free_port
    from test_supervise import procs_mentioning
    if viz.rerun_binary() is None:
        pytest.skip("no rerun binary")
    home, port = tmp_path / "home", free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("RERUN", "REACH_RERUN_PROXY")}
    env.update(REACH_HOME=str(home), REACH_RERUN_PORT=str(port))
    base = [sys.executable, "-m", "reach.services.cli", "--set", f"zenoh.router=tcp/127.0.0.1:{free_port()}"]
    run = lambda *a: subprocess.run([*base, *a], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    try:
        up = run("up", "--sims", "1", "--only", "none")
        assert up.returncode == 0, up.stderr
        deadline = time.monotonic() + 10
        while not viz.proxy_reachable(viz.proxy_url(port)) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert viz.proxy_reachable(viz.proxy_url(port))
        st = run("status")
        assert "rerun-proxy" in st.stdout and "sim/0" in st.stdout, st.stdout
        rec = viz.Recorder("t", None, viz.proxy_url(port))  # the services' tee connects
        assert rec.proxy is not None
        rec.point("world/target", np.zeros(3), (255, 0, 0, 255))
        rec.close()
        view = run("view")  # no display here: a clear message, not a hang
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            assert view.returncode == 1 and "no display" in view.stderr and "--web" in view.stderr
    finally:
        run("down")
    deadline = time.monotonic() + 10
    while (procs_mentioning(str(home)) or viz.proxy_reachable(viz.proxy_url(port))) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert procs_mentioning(str(home)) == [] and not viz.proxy_reachable(viz.proxy_url(port))


def test_evaluator_recording_has_test_entities(home, tmp_path):
    from reach.services.evaluator import runner
    from reach.services.evaluator.backends import LocalBackend
    cfg = config.load(None, TINY)
    out = tmp_path / "eval"
    runner.run(LocalBackend(cfg, home), cfg, ["E5"], out, True, sizes={"train": 60, "test": 2}, conditions=["lnr"])
    ents = read_rrd(out / "recording.rrd")
    tests = [e for e in ents if e.startswith("/world/tests/E5/lnr/")]
    assert any(e.endswith("/target") for e in tests) and any(e.endswith("/planner/executed") for e in tests)
    assert any(e.startswith("/metrics/E5/lnr/planner/") for e in ents)
