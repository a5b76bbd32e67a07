"""Errors a user can cause are one line that says what to do; the help teaches (descriptions with
units, examples, every flag explained). No services run: the router is a port nobody listens on,
reached with a short connect timeout."""

import functools
import os
import re
import signal
import time

import pytest

from reach import client
from conftest import run_cli
from reach.services import cli, commands
from reach.shared.errors import BadRequest


run = run_cli


def lines(text: str) -> list[str]:
    return [x for x in text.splitlines() if x.strip()]


@pytest.fixture
def no_router(monkeypatch):
    """A router address nobody answers at, and a 300 ms connect timeout."""
    from conftest import free_port
    monkeypatch.setattr(client, "connect", functools.partial(client.connect, connect_timeout_ms=300))
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.mark.parametrize("argv", [["learn"], ["plan", "--target", "0.45", "0.35", "0.084"], ["babble"],
                                  ["sim-check"]])
def test_no_router_is_one_line_that_says_run_reach_up(capsys, no_router, argv):
    rc, _, err = run(capsys, "--set", f"zenoh.router={no_router}", *argv)
    assert rc == 1
    assert lines(err) == [f"reach: no router at {no_router}: run `reach up` (no Zenoh router answered within 300 ms)"]


def test_a_missing_config_file_is_named(capsys):
    rc, _, err = run(capsys, "--config", "/nonexistent/reach.toml", "config")
    assert rc == 2 and lines(err) == ["reach: --config /nonexistent/reach.toml: No such file or directory: "
                                      "give a readable TOML file"]


def test_a_malformed_config_file_is_named(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[bundle\nphi = 3\n")
    rc, _, err = run(capsys, "--config", str(bad), "config")
    assert rc == 2 and len(lines(err)) == 1 and err.startswith(f"reach: configuration error in {bad}: ")


def test_learn_local_on_an_empty_home_is_one_line(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("REACH_HOME", str(tmp_path / "home"))
    rc, _, err = run(capsys, "learn", "--local")
    assert rc == 1 and lines(err) == ["reach: no training dataset stored yet: run `reach babble` first"]


@pytest.mark.parametrize("argv, words", [
    (["babble", "--starts", "3"], "reach: configuration error: babble.starts: 1 or 8"),
    (["babble", "--episodes", "0"], "reach babble: argument --episodes: expected an integer >= 1, got 0 "
                                    "(see `reach babble --help`)"),
    (["babble", "--local", "--episodes", "-5"], "expected an integer >= 1, got -5"),
    (["up", "--sims", "0"], "reach up: argument --sims: expected an integer >= 1, got 0"),
    (["babble", "--chain-length", "0"], "argument --chain-length: expected an integer >= 1, got 0"),
    (["babble", "--strategy", "chained", "--chain-length", "20000"],
     "reach: configuration error: babble.chain_length: must lie in 1..10000"),
])
def test_bad_babble_arguments_are_refused_in_one_line(capsys, no_router, argv, words):
    rc, _, err = run(capsys, "--set", f"zenoh.router={no_router}", *argv)
    assert rc == 2 and len(lines(err)) == 1 and words in err


def test_a_strategy_for_a_test_set_is_refused_in_one_line(capsys, no_router):
    rc, _, err = run(capsys, "--set", f"zenoh.router={no_router}", "babble", "--test", "--strategy", "chained")
    assert rc == 1 and lines(err) == ["reach: strategy: chained is for training sets; test sets start as the paper's"]


def test_the_client_refuses_zero_episodes():
    from reach.shared import config
    with pytest.raises(BadRequest, match="episodes: expected an integer >= 1, got 0"):
        client.babble_request(config.load(), "train", episodes=0)


def test_view_of_a_file_that_is_no_recording_says_so(capsys, tmp_path):
    md = tmp_path / "report.md"
    md.write_text("# a report\n")
    rc, _, err = run(capsys, "view", str(md))
    if "not installed" in err:
        pytest.skip("no rerun viewer")
    assert rc == 1 and lines(err) == [f"reach: {md} is not a recording (a rerun .rrd file): give a run folder "
                                      f"(runs/<run>) or its recording.rrd"]


def test_view_web_serves_without_opening_a_browser(capsys, tmp_path, monkeypatch):
    import subprocess
    rrd = tmp_path / "recording.rrd"
    rrd.write_bytes(commands.RRD_MAGIC + bytes(64))
    calls = []
    monkeypatch.setattr(subprocess, "call", lambda cmd, env=None: calls.append(cmd) or 0)
    rc, out, err = run(capsys, "view", "--web", "--web-port", "9123", str(tmp_path))
    if "not installed" in err:
        pytest.skip("no rerun viewer")
    assert rc == 0 and len(calls) == 1
    cmd = calls[0]
    # the viewer serves no file: the page fetches the recording over HTTP (services/common/rrd_http.py)
    assert "--serve-web" in cmd and "--web-viewer" not in cmd and str(rrd) not in cmd
    assert cmd[cmd.index("--web-viewer-port") + 1] == "9123"
    url = re.search(r"web viewer at (\S+)", out).group(1)
    assert url.startswith("http://127.0.0.1:9123/?url=http%3A%2F%2F127.0.0.1%3A") and url.endswith("recording.rrd")


def test_sigterm_runs_finally_blocks(monkeypatch):
    """`reach experiment` / `reach demo` bring the services they started down in a finally block:
    SIGTERM has to unwind like Ctrl-C for that to run."""
    old = signal.getsignal(signal.SIGTERM)
    ran = []
    try:
        commands.sigterm_exits()
        with pytest.raises(SystemExit) as e:
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(5)  # the handler raises here
            finally:
                ran.append(True)
        assert e.value.code == 128 + signal.SIGTERM and ran
    finally:
        signal.signal(signal.SIGTERM, old)


def _helps(parser):
    import argparse
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_subcommand_has_a_description_and_examples_and_every_flag_a_help(capsys):
    import argparse
    captured = {}
    orig = argparse.ArgumentParser.parse_args

    def grab(self, *a, **k):  # the parser main() builds, without running anything
        captured["p"] = self
        raise SystemExit(0)
    argparse.ArgumentParser.parse_args = grab
    try:
        with pytest.raises(SystemExit):
            cli.main(["config"])
    finally:
        argparse.ArgumentParser.parse_args = orig
    for name, sp in _helps(captured["p"]).items():
        text = sp.format_help()
        assert sp.description and "examples:\n  reach " in text, name
        for a in sp._actions:
            if a.option_strings and a.dest != "help":
                assert a.help, f"reach {name} {a.option_strings[0]} has no help"
    subs = _helps(captured["p"])
    assert "--general" not in subs["babble"].format_help()
    plan = " ".join(subs["plan"].format_help().split())
    assert "chest frame in metres" in plan
    exp = " ".join(subs["experiment"].format_help().split())
    assert all(n in exp for n in ("E1", "E2", "E3a", "E3b", "E4", "E5", "E6", "all"))


@pytest.mark.parametrize("when", ["coming up", "running"])
def test_experiment_that_brought_the_stack_up_brings_it_down_on_sigterm(monkeypatch, tmp_path, no_router, when):
    """`reach experiment` without --local starts the services when none are up; killed with
    SIGTERM (while they come up, or during the run) it brings them down (no supervisord left)."""
    from reach.services.common import supervise
    calls = []
    old = signal.getsignal(signal.SIGTERM)

    def term(*a, **k):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises here

    monkeypatch.setattr(supervise, "is_up", lambda home: False)
    monkeypatch.setattr(supervise, "up", term if when == "coming up" else lambda *a, **k: calls.append("up"))
    monkeypatch.setattr(supervise, "down", lambda cfg: calls.append("down") or True)
    if when == "running":
        monkeypatch.setattr(client, "connect", lambda *a, **k: term())
    try:
        with pytest.raises(SystemExit) as e:
            cli.main(["--set", f"zenoh.router={no_router}", "experiment", "E6", "--quick", "--out", str(tmp_path)])
    finally:
        signal.signal(signal.SIGTERM, old)
    assert e.value.code == 128 + signal.SIGTERM and calls[-1] == "down"
