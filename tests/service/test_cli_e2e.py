"""The README's main job in its quick form, and every experiment in quick form, as a user runs them."""

import json
import os
import subprocess
import sys

import pytest

from conftest import REPO, free_port
from test_supervise import procs_mentioning


def reach(tmp_path, *args, timeout=1500):
    env = {**os.environ, "REACH_HOME": str(tmp_path / "home"), "RERUN": "on"}
    cmd = [sys.executable, "-m", "reach.services.cli", "--set", f"zenoh.router=tcp/127.0.0.1:{free_port()}", *args]
    return subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_quick_demo_through_the_services(tmp_path):
    out = tmp_path / "demo"
    r = reach(tmp_path, "demo", "--quick", "--out", str(out))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for words in ("fk(q=", "execute:", "reached=", "planner cm/jerk", "report:", "services down"):
        assert words in r.stdout, words
    rep = json.loads((out / "report.json").read_text())
    assert "E6" in rep["experiments"]
    assert (out / "report.md").exists() and (out / "recording.rrd").stat().st_size > 1000
    assert list((out / "figures").glob("E6_*.png"))
    assert procs_mentioning(str(tmp_path / "home")) == []


@pytest.mark.slow
@pytest.mark.timeout(1500)  # about 6.5 min on a quiet 2-core machine with the seven methods
def test_all_experiments_quick_in_one_process(tmp_path):
    out = tmp_path / "all"
    r = reach(tmp_path, "experiment", "all", "--quick", "--local", "--out", str(out))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rep = json.loads((out / "report.json").read_text())
    assert set(rep["experiments"]) == {"E1", "E2", "E3a", "E3b", "E4", "E5", "E5b", "E6"}  # E8 runs by name
    md = (out / "report.md").read_text()
    assert "Paper" in md and ("agrees" in md or "disagrees" in md)
    for e in rep["experiments"]:
        assert (out / "figures" / f"{e}_box.png").exists()
        # every method on every experiment's goals, the classical pipeline included (issue 13)
        methods = {c["method"] for c in rep["experiments"][e]["table"]}
        assert {"planner", "weighted", "oracle", "replay", "nn", "lwlr", "rrtconnect"} <= methods, (e, methods)
