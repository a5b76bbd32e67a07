"""`reach`: the command line of the project. Heavy imports stay inside the commands."""

from __future__ import annotations

import argparse
import json
import sys

from reach.services import registry
from reach.services.common.cli_args import LazyChoices, add_config_args, add_flags, load_config
from reach.shared import config
from reach.shared.errors import ReachError


def cmd_config(args, cfg) -> int:
    from reach.shared import config
    from reach.shared.body import features
    data = config.to_dict(cfg)
    data["features"] = features.describe()
    try:
        from reach.shared.babbling import task
        data["task_geometry"] = task.describe(cfg)
    except (ImportError, AttributeError):
        pass
    print(json.dumps(data, indent=None if args.json else 2))
    return 0


def cmd_up(args, cfg) -> int:
    from reach.services.common import supervise
    only = tuple(args.only.split(",")) if args.only else None
    path = supervise.up(cfg, sims=args.sims, services=only, wait=args.wait)
    print(f"up: {path}")
    return 0


def cmd_down(args, cfg) -> int:
    from reach.services.common import supervise
    print("down" if supervise.down(cfg) else "not running")
    return 0


def cmd_status(args, cfg) -> int:
    from reach.services.common import supervise
    text, tokens = supervise.status(cfg)
    print(text.rstrip())
    print("liveliness: " + (", ".join(f"{s}/{i}" for s, i in tokens) or "none"))
    return 0 if tokens else 3


def cmd_sim_check(args, cfg) -> int:
    return sim_check(cfg, args.id)


def sim_check(cfg, sim_id: int = 0) -> int:
    """FK and execute against a running sim (the foundation's main job)."""
    import numpy as np
    from reach.client import connect
    from reach.shared.body import min_jerk
    q0 = np.array([0.3, -0.3, 0.2, 0.8, 0.3])
    q1 = np.array([0.9, -0.6, -0.2, 1.4, 0.6])
    n = int(round(2.0 / cfg.task.dt)) + 1
    tau = np.linspace(0, 1, n)[:, None]
    s, ds = min_jerk.profile_expanded(tau)
    ds = ds / 2.0
    cmd = np.hstack([q0 + (q1 - q0) * s, (q1 - q0) * ds])
    with connect(cfg) as c:
        fk = c.fk(q1, sim_id)
        print(f"fk(q={np.round(q1, 3).tolist()}) -> hand {np.round(fk['hand'][0], 4).tolist()} m (chest frame)")
        ex = c.execute(cmd, q0, sim_id)
        err = np.linalg.norm(ex["final_hand"] - fk["hand"][0])
        print(f"execute: {len(ex['samples'])} samples x {ex['samples'].shape[1]} features in {ex['wall_s']*1e3:.1f} ms "
              f"({(n - 1) * cfg.task.dt / ex['wall_s']:.0f}x real time); final hand {np.round(ex['final_hand'], 4).tolist()}, "
              f"{err*1e3:.2f} mm from fk of the goal")
    return 0


def _progress_bar(desc: str, total: int = 0, unit: str = "ep"):
    """A tqdm bar and the client progress callback that feeds it ({done, total, stage} messages)."""
    from tqdm import tqdm
    bar = tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True)

    def update(done, total, stage):
        if total is not None:
            bar.total = total
        if done is not None:
            bar.n = done
        if stage is not None:
            bar.set_postfix_str(stage)
        bar.refresh()

    return bar, update


def cmd_babble(args, cfg) -> int:
    from reach.client import babble_request
    kind = "test" if args.test else (args.kind or "train")
    req = babble_request(cfg, kind, args.episodes, args.starts, args.seed)  # checks starts and kind
    if args.local:
        from reach.services.babbler.run import RunParams, run_local
        from reach.services.common.supervise import home_dir
        from tqdm import tqdm
        bar = tqdm(total=req["episodes"], desc=f"babble {kind}", unit="ep")
        s = run_local(cfg, home_dir(cfg), RunParams(kind, req["episodes"], req["starts"], req["seed"]), n_sims=args.sims,
                      progress=lambda d, t: (setattr(bar, "n", d), bar.refresh()))
        bar.close()
        out = dict(dataset=s.dataset, episodes=s.episodes, new=s.new, seconds=s.seconds, eps_per_s=s.eps_per_s,
                   retried=s.retried, max_arc_error_m=s.max_arc_error_m)
    else:
        from reach.client import connect
        with connect(cfg) as c:
            bar, progress = _progress_bar(f"babble {kind}")
            try:
                out = c.babble(kind, args.episodes, args.starts, args.seed, progress=progress)
            finally:
                bar.close()
    print(f"dataset {out['dataset']}: {out['episodes']} episodes ({out['new']} new) in {out['seconds']:.1f} s "
          f"= {out['eps_per_s']:.1f} episodes/s, {out['retried']} retried, "
          f"ends on the arc within {out['max_arc_error_m'] * 1000:.2f} mm")
    return 0


def cmd_learn(args, cfg) -> int:
    flags = {flag: getattr(args, flag) for flag in config.LEARN_FLAGS}
    if args.local:
        lcfg = config.override(cfg, config.flag_overrides(flags))  # refuses bad values before importing torch
        from reach.services.common.supervise import home_dir
        from reach.services.common.pipeline import learn_and_store
        from tqdm import tqdm
        bars = []  # made at the first progress message, so that an empty home fails in one line

        def progress(stage, frac):
            if not bars:
                bars.append(tqdm(total=100, desc="learn", unit="%"))
            bars[0].n = int(frac * 100)
            bars[0].set_postfix_str(stage)
            bars[0].refresh()

        try:
            version, metrics = learn_and_store(lcfg, home_dir(cfg), args.dataset, progress)
        finally:
            for bar in bars:
                bar.close()
    else:
        from reach.client import connect
        with connect(cfg) as c:
            bar, progress = _progress_bar("learn")
            try:
                out = c.learn(args.dataset, **flags, progress=progress)
            finally:
                bar.close()
        version, metrics = out["version"], out["metrics"]
    print(f"model {version} (dataset {metrics.get('dataset')}): |A'| = {metrics.get('latent_dim')}, "
          f"test RMSE {metrics.get('test_rmse', float('nan')):.4f}, explained variance "
          f"{metrics.get('test_explained_variance', float('nan')):.3f}; {metrics.get('n_neurons')} neurons "
          f"({metrics.get('n_connected')} connected), {metrics.get('n_synapses')} synapses")
    return 0


def _plan_scene(args):
    """The scene of ``reach plan --scene FILE [--margin M]`` (None without --scene)."""
    if not getattr(args, "scene", None):
        return None
    import dataclasses
    from pathlib import Path
    from reach.shared.body.scene_file import scene_from_toml
    scene = scene_from_toml(Path(args.scene).read_text())
    return scene if args.margin is None else dataclasses.replace(scene, margin=float(args.margin))


def cmd_plan_rrtconnect(args, cfg, scene) -> int:
    """``reach plan --method rrtconnect``: the classical pipeline in this process (the reference),
    executed on sim 0 with the scene when --execute."""
    import numpy as np
    from reach.shared.baselines.rrtconnect import plan_rrtconnect
    from reach.shared.errors import ReachError
    if not args.start:
        print("reach: --method rrtconnect needs --start (joints, rad)", file=sys.stderr)
        return 2
    try:
        cp = plan_rrtconnect(cfg, np.asarray(args.start), np.asarray(args.target), scene, seed=0)
    except ReachError as e:  # a target inside an obstacle, a start outside the limits
        print(f"reach: {e}", file=sys.stderr)
        return 2
    t = cp.timing_ms
    if not cp.ok:
        print(f"reach: rrtconnect: {cp.reason} ({t['total']:.1f} ms)", file=sys.stderr)
        return 1
    out = dict(reached=True, method="rrtconnect", commands=cp.commands, path_q=cp.path_q, goal_q=cp.goal_q,
               timing_ms=t)
    if args.execute:
        from reach.services.common.zenoh_io import call, open_session
        from reach.shared.wire import keys
        msg = {"cmd": cp.commands, "start": np.asarray(args.start, float)}
        if scene is not None:
            msg.update(scene.to_dict())
        with open_session(cfg, connect_timeout_ms=5000) as session:
            ex = call(session, keys.sim(0, "execute"), msg, timeout=60)
        out.update(final_hand=ex["final_hand"], distance_m=float(np.linalg.norm(ex["final_hand"] - args.target)),
                   **{k: ex[k] for k in ("contacts", "contact_links") if k in ex})
    if args.json:
        print(json.dumps({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}))
        return 0
    print(f"rrtconnect: {len(cp.path_q)} vertices, {len(cp.commands)} commands ({cp.duration_s:.2f} s), planned in "
          f"{t['total']:.1f} ms (ik {t['ik']:.1f}, solve {t['solve']:.1f}, simplify {t['simplify']:.1f}, "
          f"time law {t['time_law']:.1f})")
    if "distance_m" in out:
        print(f"executed: final hand {np.round(out['final_hand'], 4).tolist()} m, {out['distance_m'] * 100:.2f} cm "
              f"from the target" + (f", {out['contacts']} contact steps" if "contacts" in out else ""))
    return 0


def cmd_plan(args, cfg) -> int:
    try:
        scene = _plan_scene(args)
    except (OSError, ReachError) as e:
        print(f"reach: --scene: {e}", file=sys.stderr)
        return 2
    if getattr(args, "method", "planner") == "rrtconnect":
        return cmd_plan_rrtconnect(args, cfg, scene)
    return plan(cfg, args.target, args.start, args.mode, args.execute, args.json, scene)


def plan(cfg, target, start=None, mode=None, execute=False, as_json=False, scene=None) -> int:
    """Plan (and with ``execute`` run on sim 0) a reach to ``target`` and print it; 1 on an error.
    ``scene``: a shared.body.scene.Scene whose obstacles the plan avoids and the sim executes with."""
    import numpy as np
    from reach.client import connect
    try:
        with connect(cfg) as c:
            out = c.plan(target, start, {"mode": mode} if mode else None, execute,
                         scene=scene.to_dict() if scene is not None else None)
    except ReachError as e:
        print(f"reach: {e}", file=sys.stderr)
        return 1
    if as_json:
        print(json.dumps({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items() if k != "v"}))
        return 0
    print(f"model {out['model']} ({out['mode']}): reached={out['reached']} ({out['reason']}) in {out['steps']} steps, "
          f"{len(out['commands'])} commands, planned in {out['timing_ms']['total']:.1f} ms")
    print(f"predicted final hand {np.round(out['predicted_hand'][-1], 4).tolist()} m")
    if "distance_m" in out:
        print(f"executed: final hand {np.round(out['final_hand'], 4).tolist()} m, {out['distance_m'] * 100:.2f} cm from the target")
    if "contacts" in out:
        print(f"obstacles: {out.get('n_inhibited', 0)} neurons inhibited; executed with {out['contacts']} contact steps"
              + (f" ({', '.join(out['contact_links'])})" if out["contact_links"] else ""))
    return 0


def _seeds(args) -> list[int] | None:
    """--seeds 1,2,3 as a list (None when not given)."""
    return [int(x) for x in args.seeds.split(",") if x.strip()] if getattr(args, "seeds", None) else None


def cmd_experiment(args, cfg) -> int:
    from pathlib import Path
    from reach.services.common.supervise import home_dir
    from reach.services.evaluator import runner
    names = args.names
    try:
        runner.resolve(names, args.quick)
    except ValueError as e:
        print(f"reach: {e}", file=sys.stderr)
        return 2
    home = home_dir(cfg)
    out = Path(args.out or runner.default_out(names, args.quick)).resolve()
    if args.local:
        from reach.services.evaluator.experiments import LocalBackend
        from tqdm import tqdm
        bar = tqdm(total=0, desc="experiments", unit="cond")

        def progress(stage, done, total):
            bar.total, bar.n = total, done
            bar.set_postfix_str(stage)
            bar.refresh()

        summary = runner.run(LocalBackend(cfg, home), cfg, names, out, args.quick, progress=progress,
                             seeds=_seeds(args))
        bar.close()
        from reach.services.evaluator.report import main_table
        table = main_table(summary)
    else:
        table = _via_services(cfg, names, out, args.quick, keep_up=args.keep_up, seeds=_seeds(args))
        if table is None:
            return 1
    print(table)
    print(f"report: {out / 'report.md'}\nrecording: {out / 'recording.rrd'} (open with `reach view {out}`)")
    return 0


def _experiment_names() -> list[str]:
    """The names `reach experiment` takes: the registry's, E3 (= E3a + E3b) and all."""
    from reach.services.evaluator import experiments
    return [*experiments.experiments(False), "E3", "all"]


def _is_experiment(name: str) -> bool:
    from reach.services.evaluator import runner
    try:
        runner.resolve([name], False)
    except ValueError:
        return False
    return True


def cmd_tune(args, cfg) -> int:
    """Choose parameters on the validation goals (services/evaluator/tune.py), in this process."""
    import time
    from pathlib import Path
    from reach.services.common.supervise import home_dir
    from reach.services.evaluator import tune
    out = Path(args.out or f"runs/tune-{time.strftime('%Y%m%d-%H%M%S')}{'-quick' if args.quick else ''}").resolve()
    print(tune.summary(tune.run(cfg, home_dir(cfg), out, args.quick), cfg, out))
    return 0


def _via_services(cfg, names, out, quick, keep_up=False, seeds=None):
    """Run experiments through the evaluator service, bringing the services up if needed."""
    from reach.client import NoService, connect
    from reach.services.common import supervise
    home = supervise.home_dir(cfg)
    started = not supervise.is_up(home)
    if started:
        print("bringing the services up ...", flush=True)
        _sigterm_exits()  # so that the finally below brings them down on SIGTERM too
    try:
        if started:  # inside the try: a SIGTERM while they come up brings them down as well
            supervise.up(cfg, sims=2)
        with connect(cfg) as c:
            bar, progress = _progress_bar("experiments")
            try:
                return c.experiment(names, quick, str(out), progress=progress, seeds=seeds)["table"]
            except NoService as e:
                print(f"reach: {e}", file=sys.stderr)
                return None
            finally:
                bar.close()
    finally:
        if started and not keep_up:
            supervise.down(cfg)
            print("services down", flush=True)


def _sigterm_exits() -> None:
    """SIGTERM raises SystemExit(143) in the main thread, so ``finally`` blocks run (bringing down
    the services a command started) as they do on Ctrl-C."""
    import signal

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, handler)


RRD_MAGIC = b"RRF2"  # the first bytes of a rerun recording file


def is_recording(path) -> bool:
    """Whether ``path`` is a rerun recording (.rrd): its first bytes, not its name."""
    try:
        with open(path, "rb") as f:
            return f.read(len(RRD_MAGIC)) == RRD_MAGIC
    except OSError:
        return False


def cmd_view(args, cfg) -> int:
    """RUN: open RUN/recording.rrd (or an .rrd, or every .rrd in a folder); no RUN: connect a viewer
    to the live proxy that `reach up` supervises. --web serves the web viewer on loopback instead
    (for a headless machine: forward the ports over ssh)."""
    import os
    import shutil
    import subprocess
    from pathlib import Path
    from reach.services.common import supervise, viz
    from reach.shared.env import Env
    exe = viz.rerun_binary() or shutil.which("rerun")
    if exe is None:
        print("reach: the rerun viewer is not installed (pip install rerun-sdk)", file=sys.stderr)
        return 1
    if args.run:
        p = Path(args.run)
        rrds = [p]
        if p.is_dir():  # a run folder, or a REACH_RERUN_DIR of recordings
            rrds = [p / "recording.rrd"] if (p / "recording.rrd").exists() else sorted(p.glob("*.rrd"))
        if not rrds or not all(r.exists() for r in rrds):
            print(f"reach: no recording at {p / 'recording.rrd' if p.is_dir() else p}: give a run folder "
                  f"(runs/<run>) or its recording.rrd", file=sys.stderr)
            return 1
        if bad := [r for r in rrds if not is_recording(r)]:
            print(f"reach: {bad[0]} is not a recording (a rerun .rrd file): give a run folder (runs/<run>) "
                  f"or its recording.rrd", file=sys.stderr)
            return 1
        src = [str(r) for r in rrds]
    else:
        proxy = args.proxy or Env.from_environ().rerun_proxy or viz.proxy_url()
        if not viz.proxy_reachable(proxy):
            print(f"reach: no rerun proxy answers at {proxy}: `reach up` starts one (not with RERUN=off); "
                  f"or open a run's recording with `reach view RUN`", file=sys.stderr)
            return 1
        src = [proxy]
    env = {**os.environ, **supervise.rerun_env(supervise.home_dir(cfg))}  # analytics off
    if args.web:
        from urllib.parse import quote, urlparse
        if args.run is None:
            grpc, extra = urlparse(src[0]).port, src
        else:  # the viewer serves the recording itself: a free loopback port, never the proxy's
            import socket
            with socket.socket() as sk:
                sk.bind(("127.0.0.1", 0))
                grpc = sk.getsockname()[1]
            extra = ["--port", str(grpc), *src]
        # --serve-web: serve the viewer over HTTP without trying to open a browser (--web-viewer
        # would, and on a headless machine that fails or hangs)
        cmd = [exe, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(args.web_port), *extra]
        url = quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
        print(f"reach: web viewer at http://127.0.0.1:{args.web_port}?url={url} (from another machine: "
              f"ssh -L {args.web_port}:127.0.0.1:{args.web_port} -L {grpc}:127.0.0.1:{grpc} HOST); Ctrl-C stops it",
              flush=True)
        try:
            return subprocess.call(cmd, env=env)
        except KeyboardInterrupt:
            return 0
    if sys.platform.startswith("linux") and not any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY",
                                                                                 "WAYLAND_SOCKET")):
        what = "the recording" if args.run else "the live stream"
        print(f"reach: no display (DISPLAY and WAYLAND_DISPLAY are unset): the rerun viewer needs one. "
              f"`reach view --web{' ' + args.run if args.run else ''}` serves {what} to a browser instead"
              f"{'; or copy ' + ' '.join(src) + ' to a machine with a display and run `rerun FILE`' if args.run else ''}.",
              file=sys.stderr)
        return 1
    cmd = [exe, "--bind", "127.0.0.1", "--port", "auto"]  # its own server: loopback, never the proxy's port
    return subprocess.call(cmd + (src if args.run else ["--connect", src[0]]), env=env)


def cmd_demo(args, cfg) -> int:
    """The main job: services up, babble, learn, plan and evaluate the eight-start configuration."""
    import time
    from pathlib import Path
    from reach.services.common import supervise
    t0 = time.monotonic()
    out = Path(args.out or f"runs/demo-{time.strftime('%Y%m%d-%H%M%S')}{'-quick' if args.quick else ''}").resolve()
    # E6 holds the eight-start evaluation (goals on the arc from the babbled starts) and the
    # generalization tests (held-out starts, off-arc goals), all four methods on each
    names = ["E6"]
    print(f"reach demo: {'quick ' if args.quick else ''}eight-start configuration -> {out}", flush=True)
    home = supervise.home_dir(cfg)
    if supervise.is_up(home):
        print("reach: services already up; `reach down` first", file=sys.stderr)
        return 1
    print(f"bringing the services up (router, 2 sims, {', '.join(registry.supervised())}) ...", flush=True)
    _sigterm_exits()
    try:
        supervise.up(cfg, sims=2)
        rc = sim_check(cfg, 0)
        table = _via_services(cfg, names, out, args.quick, keep_up=True)
        plan(cfg, [0.45, 0.35, 0.084], execute=True)
    finally:
        supervise.down(cfg)
        print("services down", flush=True)
    if table is None:
        return 1
    print(table)
    print(f"\nreport:    {out / 'report.md'}\nfigures:   {out / 'figures'}\nrecording: {out / 'recording.rrd'}"
          f"  (reach view {out})\ndone in {time.monotonic() - t0:.0f} s")
    return rc


class _Parser(argparse.ArgumentParser):
    """argparse, with a refusal in one line that says where the help is (not the usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see `{self.prog} --help`)\n")


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps the description; keeps the examples (the epilog) line by line."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("examples:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _sub(sub, name: str, help: str, description: str, examples: str):
    """A subcommand with a description (units included) and examples (the epilog)."""
    return sub.add_parser(name, help=help, description=description, epilog="examples:\n" + examples,
                          formatter_class=_HelpFormatter)


def main(argv: list[str] | None = None) -> int:
    p = _Parser(
        prog="reach", description="learned, neurally plausible reaching (Mahoor et al., arXiv 1801.00293)",
        epilog="examples:\n  reach up && reach babble --episodes 2400 --starts 8 && reach learn && "
               "reach plan --target 0.45 0.35 0.084 --execute\n  reach experiment E6 --quick --local\n"
               "  reach --set bundle.phi=6 experiment E5\n`reach COMMAND --help` describes each command.",
        formatter_class=_HelpFormatter)
    add_config_args(p)
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND", parser_class=_Parser)

    c = _sub(sub, "config", "print the effective configuration",
             "Print the effective configuration (defaults, then --config, then --set) as JSON, with the 23 "
             "features of a(t) (units and ranges) and the task's geometry (chest frame, m).",
             "  reach config\n  reach --set bundle.phi=6 config --json")
    c.add_argument("--json", action="store_true", help="one line of JSON (default: indented)")
    c.set_defaults(fn=cmd_config)

    c = _sub(sub, "up", "start the router and services under supervisord",
             "Start the Zenoh router, SIMS MuJoCo sims and the services under supervisord (logs and the "
             "supervisord socket under $REACH_HOME, default var/); waits until each announces itself.",
             "  reach up\n  reach up --sims 4 --wait 120\n  reach up --only planner,learner")
    c.add_argument("--sims", type=positive_int, default=2, help="how many sim processes (sim/0..N-1; default 2)")
    c.add_argument("--only", help=f"comma-separated services besides the sims, of {','.join(registry.supervised())} "
                                  f"(default: all)")
    c.add_argument("--wait", type=float, default=60.0, help="seconds to wait for liveliness (0: do not wait)")
    c.set_defaults(fn=cmd_up)

    _sub(sub, "down", "stop everything", "Stop the services and supervisord that `reach up` started.",
         "  reach down").set_defaults(fn=cmd_down)
    _sub(sub, "status", "supervisorctl status and liveliness tokens",
         "Show supervisorctl's status and the services that announce themselves on Zenoh (exit 3: none).",
         "  reach status").set_defaults(fn=cmd_status)

    c = _sub(sub, "sim-check", "fk and execute against a running sim",
             "Forward kinematics of one pose and a 2 s minimum-jerk reach executed on a running sim; prints "
             "the hand (chest frame, m), the execution's speed and the final hand's distance (mm) from the fk.",
             "  reach sim-check\n  reach sim-check --id 1")
    c.add_argument("--id", type=int, default=0, help="which sim (sim/<id>; default 0)")
    c.set_defaults(fn=cmd_sim_check)

    c = _sub(sub, "babble", "motor babbling: a training set, or test goals with --test/--kind",
             "Motor babbling: random reaches from the start poses to goals on the arc (chest frame; the arc "
             "is 0.50 m in radius, 0.15 m below the left shoulder), planned by the oracle (IK + minimum jerk "
             "with a random via-point) and executed on every live sim; each episode is stored under "
             "$REACH_HOME/data/<kind>-s<starts>-n<episodes>-seed<seed>/. A rerun resumes.",
             "  reach babble --episodes 2400 --starts 8\n  reach babble --test --starts 8\n"
             "  reach babble --kind heldout --starts 8\n  reach babble --local --episodes 200 --sims 2")
    c.add_argument("--episodes", type=positive_int,
                   help="episodes, >= 1 (default: babble.episodes for training, the paper's test sizes for "
                        "test sets)")
    c.add_argument("--starts", type=int, default=1,
                   help=f"1 (fixed start) or task.n_starts ({config.TaskConf().n_starts}): babble.starts")
    c.add_argument("--seed", type=int, help="episode i draws from default_rng([seed, i]) (default: babble.seed, "
                                            "babble.test_seed for test sets)")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--test", action="store_true", help="held-out test goals with oracle trajectories")
    g.add_argument("--kind", choices=LazyChoices(_babble_kinds),
                   help="heldout: E6 test goals from held-out starts; offarc: E6 goals off the arc")
    c.add_argument("--local", action="store_true", help="run in this process (no services needed)")
    c.add_argument("--sims", type=positive_int, default=1, help="with --local: MuJoCo sims in this process "
                                                                "(default 1)")
    c.set_defaults(fn=cmd_babble)

    c = _sub(sub, "learn", "the three passes on a dataset (default: the newest training set)",
             "The three passes of the paper's section V on a babbled dataset: the autoencoder (23 features "
             "-> |A'|), the RBF neural map (resolution in medRes units) and the Hebbian bundles B (width phi); "
             "the model is stored as $REACH_HOME/models/<version>/ and made CURRENT.",
             "  reach learn\n  reach learn --latent-dim 6 --phi 3\n"
             "  reach learn --local --dataset train-s8-n2400-seed1")
    c.add_argument("--dataset", help="a stored dataset's name, e.g. train-s8-n2400-seed1 (default: the newest "
                                     "training set)")
    add_flags(c, config.LEARN_FLAGS, {"latent_dim": "|A'|", "phi": "bundle width",
                                      "resolution_factor": "1, 2, 3 x medRes", "variant": "bundle formation"})
    c.add_argument("--local", action="store_true", help="learn in this process (no services needed)")
    c.set_defaults(fn=cmd_learn)

    c = _sub(sub, "plan", "plan a reach to a Cartesian target (chest frame, m)",
             "Plan a reach with the CURRENT model to a target given in the chest frame in metres (x forward, "
             "y left, z up; the left shoulder is at (0, 0.185, 0.234), the babbling arc at z = 0.084); with "
             "--execute run it on sim 0 and report the final hand's distance from the target (cm).",
             "  reach plan --target 0.45 0.35 0.084\n  reach plan --target 0.45 0.35 0.084 --execute\n"
             "  reach plan --target 0.4 0.1 0.084 --mode faithful --json")
    c.add_argument("--target", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="the target in the chest frame, m (x forward, y left, z up)")
    c.add_argument("--start", type=float, nargs=5, metavar="Q", help="start joints J0..J4 (rad); default: the "
                                                                     "sim's state")
    c.add_argument("--mode", choices=config.choices(config.PlanConf, "mode"), help="plan.mode for this plan")
    c.add_argument("--execute", action="store_true", help="execute on sim 0 and report the distance")
    c.add_argument("--json", action="store_true", help="print the planner's whole reply as one line of JSON "
                                                       "(arrays as lists; m, rad, ms)")
    c.add_argument("--method", choices=("planner", "rrtconnect"), default="planner",
                   help="rrtconnect: the classical pipeline (IK + RRTConnect + time law) in this process, as a reference")
    c.add_argument("--scene", metavar="FILE", help="a TOML scene file of obstacles (shared/body/scene_file.py)")
    c.add_argument("--margin", type=float, help="planning clearance (m), overrides the scene file's")
    c.set_defaults(fn=cmd_plan)

    c = _sub(sub, "experiment", "the paper's experiments: E1..E6, E3 (= E3a + E3b), E5b (eta_D), E8 (obstacles) or all",
             "The paper's experiments (section VI) and E6, each method on the same test goals; writes "
             "report.md, report.json, figures/, results.jsonl and recording.rrd to the run folder. NAME: "
             "E1 (|A'|), E2 (training size), E3a/E3b (bundle width phi, one / eight starts), E3 (= E3a + E3b), "
             "E4 (map resolution), E5 (bundle formation), E6 (held-out starts, off-arc goals), E5b (eta_D in 1, 0.1, 0.01), E8 (obstacles, with RRTConnect; not in all), or all. "
             "Distances in cm, norm jerk unitless.",
             "  reach experiment E6 --quick --local\n  reach experiment E1 E2 --out runs/e1e2\n"
             "  reach experiment all")
    c.add_argument("names", nargs="+", metavar="NAME", choices=LazyChoices(_experiment_names, _is_experiment),
                   help="E1, E2, E3a, E3b, E3, E4, E5, E5b, E6, E8 or all")
    c.add_argument("--quick", action="store_true", help="small sizes (CI)")
    c.add_argument("--local", action="store_true", help="in this process through the functional core (fast)")
    c.add_argument("--out", help="run folder (default: runs/<time>-<names>)")
    c.add_argument("--keep-up", dest="keep_up", action="store_true", help="leave services it started running")
    c.add_argument("--seeds", help="babbling seeds to run each experiment with, e.g. 1,2,3 (the report gives "
                                   "the spread between them; default: babble.seed)")
    c.set_defaults(fn=cmd_experiment)

    c = _sub(sub, "tune", "choose the default mode's and LWLR's parameters on the validation goals",
             "Score a small grid of the default mode's parameters (plan.goal_radius in m, goal_seed_waves, "
             "start_group, smooth_sigma in neurons), one at a time, by the median end distance (cm) on the "
             "validation goals (babble.validation_seed, used for nothing else), in this process; prints the "
             "choice as --set overrides and writes tune.json. Reported experiments use the configured values "
             "unless you pass those overrides.",
             "  reach tune --quick\n  reach tune --out runs/tune")
    c.add_argument("--quick", action="store_true", help="small sizes (400 training trajectories, 16 goals)")
    c.add_argument("--out", help="run folder for tune.json (default: runs/tune-<time>)")
    c.set_defaults(fn=cmd_tune)

    c = _sub(sub, "view", "open a run's recording in the rerun viewer, or the live stream",
             "Open a run's recording (RUN/recording.rrd, an .rrd, or every .rrd in a folder) in the rerun "
             "viewer, or with no RUN connect to the live proxy that `reach up` supervises. --web serves the "
             "web viewer on 127.0.0.1 without opening a browser (for a headless machine: forward the ports "
             "over ssh).",
             "  reach view runs/demo-20260101-120000\n  reach view --web runs/demo-20260101-120000\n  reach view")
    c.add_argument("run", nargs="?", help="run folder or .rrd file (default: connect to the live proxy)")
    c.add_argument("--proxy", help="live proxy URL (default: $REACH_RERUN_PROXY, else "
                                   "rerun+http://127.0.0.1:$REACH_RERUN_PORT/proxy, port 9876)")
    c.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 (no display needed)")
    c.add_argument("--web-port", dest="web_port", type=int, default=9090,
                   help="the web viewer's HTTP port on 127.0.0.1 (default 9090)")
    c.set_defaults(fn=cmd_view)

    c = _sub(sub, "demo", "the main job: up, babble, learn, plan, evaluate, report, down",
             "The main job: bring the services up, check the sim, babble the eight-start configuration, "
             "learn, evaluate E6 (distances in cm, norm jerk unitless), plan and execute one reach, write the "
             "report and the recording to the run folder, print the summary table, bring everything down.",
             "  reach demo\n  reach demo --quick --out runs/try")
    c.add_argument("--quick", action="store_true", help="small sizes (a few minutes)")
    c.add_argument("--out", help="run folder (default: runs/demo-<time>)")
    c.set_defaults(fn=cmd_demo)

    args = p.parse_args(argv)
    try:
        cfg = load_config(args)
    except OSError as e:  # --config FILE that cannot be read
        print(f"reach: --config {args.config}: {e.strerror or e}: give a readable TOML file", file=sys.stderr)
        return 2
    except ValueError as e:  # a ConfigError, or TOML that does not parse (tomllib's error is a ValueError)
        where = "" if isinstance(e, config.ConfigError) or not args.config else f" in {args.config}"
        print(f"reach: configuration error{where}: {e}", file=sys.stderr)
        return 2
    try:
        return args.fn(args, cfg)
    except config.ConfigError as e:
        print(f"reach: configuration error: {e}", file=sys.stderr)
        return 2
    except ReachError as e:  # no router, no service, an error reply: the message says what to do
        print(f"reach: {e}", file=sys.stderr)
        return 1


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (0 must not silently mean the default)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def _babble_kinds() -> tuple[str, ...]:
    from reach.shared.babbling import babble
    return babble.KINDS


if __name__ == "__main__":
    sys.exit(main())
