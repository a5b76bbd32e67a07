"""reach up / status / down under a real supervisord, leaving nothing running."""

import os
import subprocess
import sys
import time
from pathlib import Path

from conftest import REPO, free_port


def procs_mentioning(text: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                stat = (d / "stat").read_text().split()
            except OSError:
                continue
            if text in cmd and stat[2] != "Z" and int(d.name) != os.getpid():
                out.append(int(d.name))
    return out


def test_up_status_down_leaves_nothing(tmp_path):
    home = tmp_path / "home"
    env = {**os.environ, "REACH_HOME": str(home), "RERUN": "off"}
    base = [sys.executable, "-m", "reach.services.cli", "--set", f"zenoh.router=tcp/127.0.0.1:{free_port()}"]
    run = lambda *a, **k: subprocess.run([*base, *a], cwd=REPO, env=env, capture_output=True, text=True, timeout=120, **k)
    try:
        up = run("up", "--sims", "2", "--only", "babbler")
        assert up.returncode == 0, up.stderr
        st = run("status")
        assert st.returncode == 0, st.stdout + st.stderr
        for name in ("router", "sim-0", "sim-1", "babbler"):
            assert name in st.stdout and "RUNNING" in st.stdout
        assert "sim/0" in st.stdout and "sim/1" in st.stdout and "babbler/0" in st.stdout
        assert procs_mentioning(str(home))
        again = run("up")
        assert again.returncode != 0 and "already up" in again.stderr
        assert (home / "logs").exists() and any((home / "logs").glob("sim-0*.log"))
    finally:
        down = run("down")
    assert down.returncode == 0 and "down" in down.stdout
    deadline = time.monotonic() + 10
    while procs_mentioning(str(home)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert procs_mentioning(str(home)) == []
    st = run("status")
    assert st.returncode == 3 and "not running" in st.stdout
