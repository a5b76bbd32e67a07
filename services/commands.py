"""The commands of `reach` (what each subcommand does); services/cli.py builds the parser and
dispatches to them. Heavy imports stay inside the commands, so `reach --help` stays fast."""

from __future__ import annotations

import json
import sys
import time

from reach.services import registry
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


def progress_bar(desc: str, total: int = 0, unit: str = "ep"):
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
    # checks starts, kind and the strategy
    req = babble_request(cfg, kind, args.episodes, args.starts, args.seed, args.strategy, args.chain_length)
    if args.local and req.get("strategy") == "curious":
        from reach.services.babbler import curious
        from reach.services.common.supervise import home_dir
        t0 = time.monotonic()
        rec = curious.run_curious(cfg, home_dir(cfg), req["episodes"], req["starts"], req["seed"], req["curious_batch"],
                                  progress=lambda what, d, n: print(f"{what}: {d}/{n}", flush=True))
        print(f"dataset {rec['dataset']}: {rec['episodes']} curious episodes in {len(rec['batches'])} batches, "
              f"{time.monotonic() - t0:.1f} s; the interest record is curious.json beside it")
        return 0
    if args.local:
        from reach.services.babbler.run import RunParams, run_local
        from reach.services.common.supervise import home_dir
        from tqdm import tqdm
        p = RunParams(kind, req["episodes"], req["starts"], req["seed"], req.get("strategy", "paper"),
                      req.get("chain_length", cfg.babble.chain_length))
        bar = tqdm(total=req["episodes"], desc=f"babble {kind}", unit="ep")
        s = run_local(cfg, home_dir(cfg), p, n_sims=args.sims, progress=lambda d, t: (setattr(bar, "n", d), bar.refresh()))
        bar.close()
        out = dict(dataset=s.dataset, episodes=s.episodes, new=s.new, seconds=s.seconds, eps_per_s=s.eps_per_s,
                   retried=s.retried, max_arc_error_m=s.max_arc_error_m)
    else:
        from reach.client import connect
        with connect(cfg) as c:
            bar, progress = progress_bar(f"babble {kind}")
            try:
                out = c.babble(kind, args.episodes, args.starts, args.seed, progress=progress, strategy=args.strategy,
                               chain_length=args.chain_length)
            finally:
                bar.close()
        if "batches" in out:  # curious: its goals lie around the arc, not on it
            print(f"dataset {out['dataset']}: {out['episodes']} curious episodes ({out['new']} new) in "
                  f"{out['batches']} batches, {out['seconds']:.1f} s, {out['retried']} retried, model {out['model']}; "
                  "the interest record is curious.json beside it")
            return 0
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
            bar, progress = progress_bar("learn")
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


def plan_scene(args):
    """The scene of ``reach plan --scene FILE [--margin M]`` (None without --scene)."""
    if not getattr(args, "scene", None):
        return None
    import dataclasses
    from pathlib import Path
    from reach.shared.body.scene_file import scene_from_toml
    from reach.shared.body.scene import scene_from_obstacles
    scene = scene_from_toml(Path(args.scene).read_text())
    if args.margin is None:
        return scene
    # through scene_from_obstacles: a --margin is checked as a request's margin is ([0, MAX_MARGIN_M])
    return dataclasses.replace(scene, margin=scene_from_obstacles([], args.margin).margin)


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
        scene = plan_scene(args)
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
    print("\n".join(plan_lines(out)))
    return 0


def plan_lines(out: dict) -> list[str]:
    """What ``reach plan`` prints of a planner reply ``out`` (services/planner/service.py)."""
    import numpy as np
    lines = [f"model {out['model']} ({out['mode']}): reached={out['reached']} ({out['reason']}) in {out['steps']} steps, "
             f"{len(out['commands'])} commands, planned in {out['timing_ms']['total']:.1f} ms",
             f"predicted final hand {np.round(out['predicted_hand'][-1], 4).tolist()} m"]
    if "distance_m" in out:
        lines.append(f"executed: final hand {np.round(out['final_hand'], 4).tolist()} m, "
                     f"{out['distance_m'] * 100:.2f} cm from the target")
    if "n_inhibited" in out:  # planned with obstacles
        grown = (f", each neuron's grown by {out['error_kappa']:g} x its body error (plan.error_ladder)"
                 if out.get("error_kappa") else "")
        line = (f"obstacles: {out['n_inhibited']} neurons inhibited at clearance {out.get('clearance_m', 0.0):g} m"
                f"{grown}")
        if "contacts" in out:
            line += f"; executed with {out['contacts']} contact steps" + (
                f" ({', '.join(out['contact_links'])})" if out["contact_links"] else "")
        lines.append(line)
    return lines


def sigterm_exits() -> None:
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
        import socket
        from urllib.parse import quote, urlparse
        from reach.services.common.rrd_http import RecordingServer
        if args.run is None:
            grpc, extra, files = urlparse(src[0]).port, src, None
            sources = [f"rerun+http://127.0.0.1:{grpc}/proxy"]
        else:  # the recording goes over HTTP (rrd_http.py says why); the viewer's gRPC port is a free one, never the proxy's
            with socket.socket() as sk:
                sk.bind(("127.0.0.1", 0))
                grpc = sk.getsockname()[1]
            extra, files = ["--port", str(grpc)], RecordingServer([Path(s) for s in src])
            sources = files.urls
        # --serve-web: serve the viewer over HTTP without trying to open a browser (--web-viewer
        # would, and on a headless machine that fails or hangs)
        cmd = [exe, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(args.web_port), *extra]
        query = "&".join(f"url={quote(u, safe='')}" for u in sources)
        port = grpc if files is None else files.port
        print(f"reach: web viewer at http://127.0.0.1:{args.web_port}/?{query} (from another machine: "
              f"ssh -L {args.web_port}:127.0.0.1:{args.web_port} -L {port}:127.0.0.1:{port} HOST); Ctrl-C stops it",
              flush=True)
        try:
            return subprocess.call(cmd, env=env)
        except KeyboardInterrupt:
            return 0
        finally:
            if files is not None:
                files.close()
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
    sigterm_exits()
    try:
        supervise.up(cfg, sims=2)
        rc = sim_check(cfg, 0)
        from reach.services.experiment_commands import via_services
        table = via_services(cfg, names, out, args.quick, keep_up=True)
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
