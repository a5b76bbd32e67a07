"""Bring the services up and down under supervisord; status from supervisorctl and liveliness."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from reach.shared import config as config_mod
from reach.shared.config import Config
from reach.shared.env import Env

from reach.services import registry
from reach.services.common.zenoh_io import DEPLOY

COMMON = """directory={cwd}
autostart=true
autorestart=true
startsecs=1
startretries=10
stopasgroup=true
killasgroup=true
stopsignal=TERM
stopwaitsecs=10
redirect_stderr=true
stdout_logfile={home}/logs/%(program_name)s.log
stdout_logfile_maxbytes=20MB
stdout_logfile_backups=2
environment=PYTHONUNBUFFERED="1",REACH_HOME="{home}"{env}"""

RERUN_PROXY = "rerun-proxy"  # the supervised rerun gRPC proxy (optional: services run without it)


def home_dir(cfg: Config) -> Path:
    """The run folder (data, models, logs, sockets): $REACH_HOME, else cfg.paths.home."""
    return Path(Env.from_environ().home or cfg.paths.home).resolve()


def conf_path(home: Path) -> Path:
    return home / "supervisor" / "supervisord.conf"


def render(cfg: Config, home: Path, sims: int = 2, services: tuple[str, ...] | None = None) -> Path:
    """Write the effective configuration and supervisord.conf under ``home``; return the conf path."""
    for sub in ("supervisor", "logs"):
        (home / sub).mkdir(parents=True, exist_ok=True)
    cfg_file = home / "config.toml"
    cfg_file.write_text(config_mod.to_toml(cfg))
    proxy = rerun_proxy(home)
    env = f',REACH_RERUN_PROXY="{proxy[1]}"' if proxy else ""
    common = COMMON.format(cwd=Path.cwd(), home=home, env=env)
    py = sys.executable
    args = f"--config {cfg_file}"
    progs = [proxy[0]] if proxy else []
    for p in registry.programs(sims, services):  # services=("none",) starts only the sims
        if importlib.util.find_spec(p.module) is None:  # a service not installed is left out
            continue
        cmd = " ".join([py, "-m", p.module, *p.args, args])
        progs.append(f"[program:{p.name}]\ncommand={cmd}\npriority={p.priority}\n{common}\n")
    text = (DEPLOY / "supervisord.conf").read_text()
    text = text.replace("{home}", str(home)).replace("{python}", py).replace("{config_args}", args)
    text = text.replace("{common}", common).replace("{programs}", "\n".join(progs))
    path = conf_path(home)
    path.write_text(text)
    return path


def rerun_proxy(home: Path) -> tuple[str, str] | None:
    """([program:rerun-proxy] block, its URL) for a headless rerun gRPC proxy on loopback, which
    the services tee their recordings to (REACH_RERUN_PROXY) and ``reach view`` connects a viewer
    to; None (no proxy, nothing blocks) with RERUN=off, when REACH_RERUN_PROXY is already set (the
    services inherit it), or when the rerun binary is not installed.

    It runs the real binary from the rerun-sdk wheel (the .venv/bin/rerun wrapper would leave it
    running when stopped), bound to 127.0.0.1 only, with usage analytics off: its config and data
    folders point at <home>/rerun, which holds an analytics.json that disables them."""
    from reach.services.common import viz
    if (env := Env.from_environ()).rerun_off or env.rerun_proxy:
        return None
    exe = viz.rerun_binary()
    if exe is None:
        return None
    port = viz.proxy_port()
    if viz.proxy_reachable(viz.proxy_url(port), timeout=0.2):
        print(f"reach: port {port} is taken (another rerun?): no rerun proxy, live viewing off "
              f"(REACH_RERUN_PORT picks another port)", file=sys.stderr)
        return None
    env = ",".join(f'{k}="{v}"' for k, v in rerun_env(home).items())
    block = (f"[program:{RERUN_PROXY}]\ncommand={exe} --serve-grpc --bind 127.0.0.1 --port {port} --threads 1\n"
             f"priority=5\n{COMMON.format(cwd=Path.cwd(), home=home, env=',' + env)}\n")
    return block, viz.proxy_url(port)


def rerun_env(home: Path) -> dict[str, str]:
    """Environment for a rerun binary with usage analytics off: its config and data folders under
    <home>/rerun, the config an analytics.json that disables them (written once, before any run,
    so not even the first run queues an event)."""
    root = home / "rerun"
    conf = root / "config" / "rerun" / "analytics.json"
    if not conf.exists():
        import uuid
        conf.parent.mkdir(parents=True, exist_ok=True)
        conf.write_text(json.dumps(dict(analytics_enabled=False, analytics_id=uuid.uuid4().hex, metadata={},
                                        config_file_path=str(conf),
                                        data_dir_path=str(root / "data" / "rerun" / "analytics"))))
    return {"XDG_CONFIG_HOME": str(root / "config"), "XDG_DATA_HOME": str(root / "data")}


def _pid(home: Path) -> int | None:
    try:
        pid = int((home / "supervisor" / "supervisord.pid").read_text().strip())
        os.kill(pid, 0)
        return pid
    except (OSError, ValueError):
        return None


def is_up(home: Path) -> bool:
    return _pid(home) is not None


def expected(home: Path) -> list[tuple[str, str]]:
    """(service, instance) tokens the rendered configuration will hold."""
    out = []
    for line in conf_path(home).read_text().splitlines():
        if line.startswith("[program:") and not line.startswith(("[program:router", f"[program:{RERUN_PROXY}")):
            name = line[len("[program:"):-1]
            out.append(("sim", name.split("-", 1)[1]) if name.startswith("sim-") else (name, "0"))
    return out


def up(cfg: Config, sims: int = 2, services: tuple[str, ...] | None = None, wait: float = 60.0) -> Path:
    """Start supervisord with the router, ``sims`` sims and the services; wait for liveliness."""
    home = home_dir(cfg)
    if is_up(home):
        raise RuntimeError(f"already up (supervisord pid {_pid(home)}); `reach down` first")
    path = render(cfg, home, sims, services)
    subprocess.run([sys.executable, "-m", "supervisor.supervisord", "-c", str(path)], check=True)
    if wait:
        from reach.services.common.zenoh_io import open_session, wait_alive
        with open_session(cfg) as s:
            wait_alive(s, expected(home), timeout=wait)
    return path


def supervisorctl(home: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "supervisor.supervisorctl", "-c", str(conf_path(home)), *args],
                          capture_output=True, text=True)


def down(cfg: Config, timeout: float = 20.0) -> bool:
    """Shut supervisord down (it stops every program as a group) and wait until it is gone."""
    home = home_dir(cfg)
    pid = _pid(home)
    if pid is None:
        return False
    supervisorctl(home, "shutdown")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and _alive_pid(pid):
        time.sleep(0.1)
    if _alive_pid(pid):
        os.kill(pid, signal.SIGKILL)
    return True


def _alive_pid(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:  # a zombie child of ours counts as gone
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


def status(cfg: Config) -> tuple[str, list[tuple[str, str]]]:
    """(supervisorctl status text, live tokens)."""
    home = home_dir(cfg)
    if not is_up(home):
        return "supervisord is not running", []
    text = supervisorctl(home, "status").stdout
    from reach.services.common.zenoh_io import alive, open_session
    with open_session(cfg) as s:
        tokens = alive(s)
    return text, tokens
