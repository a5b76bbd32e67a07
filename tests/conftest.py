"""Fixtures that run real services on loopback: a router on a free port and service processes,
each cleaned up by PID (process group) whatever the test does."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Procs:
    """Spawned service processes, each in its own process group, killed by PID at the end."""

    def __init__(self, tmp: Path, port: int):
        self.tmp, self.port = tmp, port
        self.sets = [f"zenoh.router=tcp/127.0.0.1:{port}"]
        self.env = {**os.environ, "REACH_HOME": str(tmp / "home"), "PYTHONUNBUFFERED": "1", "RERUN": "off"}
        self.procs: dict[str, subprocess.Popen] = {}

    def args(self, extra_sets: list[str] | None = None) -> list[str]:
        out = []
        for s in self.sets + (extra_sets or []):
            out += ["--set", s]
        return out

    def start(self, name: str, module: str, *args: str, sets: list[str] | None = None,
              prefix: list[str] | None = None) -> subprocess.Popen:
        """``prefix``: a command the process runs under (``ip netns exec NS``: it execs, the PID
        stays the service's)."""
        log = open(self.tmp / f"{name}.log", "w")
        p = subprocess.Popen([*(prefix or []), sys.executable, "-m", module, *args, *self.args(sets)], cwd=REPO,
                             env=self.env,
                             stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs[name] = p
        return p

    def start_core(self) -> None:
        """The router, sim 0, the babbler, the learner and the planner: the stack a fault or
        security scenario runs against (wait for their liveliness tokens afterwards)."""
        self.start("router", "reach.services.router")
        self.start("sim-0", "reach.services.sim", "--id", "0")
        for name in ("babbler", "learner", "planner"):
            self.start(name, f"reach.services.{name}")

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        p = self.procs.pop(name)
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            pass
        p.wait(timeout=10)

    def stop_all(self) -> None:
        for name in list(self.procs):
            p = self.procs[name]
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 5
        for name, p in list(self.procs.items()):
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        self.procs.clear()

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()


@pytest.fixture
def procs(tmp_path):
    p = Procs(tmp_path, free_port())
    p.start("router", "reach.services.router")
    try:
        yield p
    finally:
        p.stop_all()


@pytest.fixture
def cfg(procs):
    from reach.shared import config
    return config.load(None, procs.sets)


@pytest.fixture
def session(cfg):
    from reach.services.common.zenoh_io import open_session
    with open_session(cfg, connect_timeout_ms=10000) as s:
        yield s


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``reach ARGV`` run in this process (argparse refusals
    included)."""
    from reach.services import cli
    try:
        rc = cli.main(list(argv))
    except SystemExit as e:  # argparse refusals
        rc = e.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def make_tiny_models(home: Path) -> Path:
    """Store a tiny model under ``home`` (60 babbled episodes from the eight starts, a
    300-update autoencoder); return its models folder (copy it into a service's REACH_HOME)."""
    from reach.services.babbler.run import RunParams, run_local
    from reach.services.common import store
    from reach.services.common.store import DatasetStore
    from reach.shared import config
    from reach.shared.learning.learn import learn
    cfg = config.load(None, ["ae.max_updates=300"])
    p = RunParams("train", 60, 8, cfg.babble.seed)
    run_local(cfg, home, p)
    store.save_model(home, learn(DatasetStore(home, p.name()).load(), cfg))
    return home / "models"


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory) -> Path:
    """The models folder of a tiny stored model, made once per session (make_tiny_models)."""
    return make_tiny_models(tmp_path_factory.mktemp("tiny-model") / "home")
