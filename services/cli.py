"""`reach`: the command line of the project. Heavy imports stay inside the commands."""

from __future__ import annotations

import argparse
import json
import sys

from services.common.cli_args import add_config_args, load_config


def cmd_config(args, cfg) -> int:
    from shared import config, features
    data = config.to_dict(cfg)
    data["features"] = features.describe()
    try:
        from shared import task
        data["task_geometry"] = task.describe(cfg)
    except (ImportError, AttributeError):
        pass
    print(json.dumps(data, indent=None if args.json else 2))
    return 0


def cmd_up(args, cfg) -> int:
    from services.common import supervise
    only = tuple(args.only.split(",")) if args.only else None
    path = supervise.up(cfg, sims=args.sims, services=only, wait=args.wait)
    print(f"up: {path}")
    return 0


def cmd_down(args, cfg) -> int:
    from services.common import supervise
    print("down" if supervise.down(cfg) else "not running")
    return 0


def cmd_status(args, cfg) -> int:
    from services.common import supervise
    text, tokens = supervise.status(cfg)
    print(text.rstrip())
    print("liveliness: " + (", ".join(f"{s}/{i}" for s, i in tokens) or "none"))
    return 0 if tokens else 3


def cmd_sim_check(args, cfg) -> int:
    """FK and execute against a running sim (the foundation's main job)."""
    import numpy as np
    from services.common.zenoh_io import call, open_session
    from shared import keys
    q0 = np.array([0.3, -0.3, 0.2, 0.8, 0.3])
    q1 = np.array([0.9, -0.6, -0.2, 1.4, 0.6])
    n = int(round(2.0 / cfg.task.dt)) + 1
    tau = np.linspace(0, 1, n)[:, None]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / 2.0
    cmd = np.hstack([q0 + (q1 - q0) * s, (q1 - q0) * ds])
    with open_session(cfg, connect_timeout_ms=5000) as session:
        fk = call(session, keys.sim(args.id, "fk"), {"q": q1})
        print(f"fk(q={np.round(q1, 3).tolist()}) -> hand {np.round(fk['hand'][0], 4).tolist()} m (chest frame)")
        ex = call(session, keys.sim(args.id, "execute"), {"cmd": cmd, "start": q0})
        err = np.linalg.norm(ex["final_hand"] - fk["hand"][0])
        print(f"execute: {len(ex['samples'])} samples x {ex['samples'].shape[1]} features in {ex['wall_s']*1e3:.1f} ms "
              f"({(n - 1) * cfg.task.dt / ex['wall_s']:.0f}x real time); final hand {np.round(ex['final_hand'], 4).tolist()}, "
              f"{err*1e3:.2f} mm from fk of the goal")
    return 0


def _progress_bar(session, key: str, desc: str):
    """A tqdm bar fed by a progress key ({done, total} messages); returns (bar, subscriber)."""
    from tqdm import tqdm
    from shared import codec
    bar = tqdm(total=0, desc=desc, unit="ep", dynamic_ncols=True)

    def on(sample):
        m = codec.decode_raw(sample.payload.to_bytes())
        bar.total = m.get("total", bar.total)
        bar.n = m.get("done", bar.n)
        if "stage" in m:
            bar.set_postfix_str(m["stage"])
        bar.refresh()

    return bar, session.declare_subscriber(key, on)


def cmd_babble(args, cfg) -> int:
    kind = "test" if args.test else ("general" if args.general else "train")
    seed = args.seed if args.seed is not None else (cfg.babble.seed if kind == "train" else cfg.babble.test_seed)
    episodes = args.episodes or (cfg.babble.episodes if kind == "train" else
                                 cfg.babble.test_goals_one_start if args.starts == 1 else
                                 cfg.babble.test_goals_per_start * args.starts)
    if args.local:
        from services.babbler.run import RunParams, run_local
        from services.common.supervise import home_dir
        from tqdm import tqdm
        bar = tqdm(total=episodes, desc=f"babble {kind}", unit="ep")
        s = run_local(cfg, home_dir(cfg), RunParams(kind, episodes, args.starts, seed), n_sims=args.sims,
                      progress=lambda d, t: (setattr(bar, "n", d), bar.refresh()))
        bar.close()
        out = dict(dataset=s.dataset, episodes=s.episodes, new=s.new, seconds=s.seconds, eps_per_s=s.eps_per_s,
                   retried=s.retried, max_arc_error_m=s.max_arc_error_m)
    else:
        from services.common.zenoh_io import NoReply, call, open_session
        from shared import keys
        with open_session(cfg, connect_timeout_ms=5000) as session:
            bar, sub = _progress_bar(session, keys.BABBLER_PROGRESS, f"babble {kind}")
            try:
                out = call(session, keys.BABBLER_RUN, dict(episodes=episodes, starts=args.starts, seed=seed, kind=kind),
                           timeout=6 * 3600)
            except NoReply:
                print("reach: no babbler answers: start the services with `reach up`", file=sys.stderr)
                return 1
            finally:
                sub.undeclare()
                bar.close()
    print(f"dataset {out['dataset']}: {out['episodes']} episodes ({out['new']} new) in {out['seconds']:.1f} s "
          f"= {out['eps_per_s']:.1f} episodes/s, {out['retried']} retried, "
          f"ends on the arc within {out['max_arc_error_m'] * 1000:.2f} mm")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="reach", description="learned, neurally plausible reaching (Mahoor et al.)")
    add_config_args(p)
    sub = p.add_subparsers(dest="cmd", required=True)

    c = sub.add_parser("config", help="print the effective configuration")
    c.add_argument("--json", action="store_true", help="one line of JSON")
    c.set_defaults(fn=cmd_config)

    c = sub.add_parser("up", help="start the router and services under supervisord")
    c.add_argument("--sims", type=int, default=2)
    c.add_argument("--only", help="comma-separated services besides the sims (default: all)")
    c.add_argument("--wait", type=float, default=60.0, help="seconds to wait for liveliness (0: do not wait)")
    c.set_defaults(fn=cmd_up)

    sub.add_parser("down", help="stop everything").set_defaults(fn=cmd_down)
    sub.add_parser("status", help="supervisorctl status and liveliness tokens").set_defaults(fn=cmd_status)

    c = sub.add_parser("sim-check", help="fk and execute against a running sim")
    c.add_argument("--id", type=int, default=0)
    c.set_defaults(fn=cmd_sim_check)

    c = sub.add_parser("babble", help="motor babbling: a training set, or test goals with --test/--general")
    c.add_argument("--episodes", type=int, help="episodes (default: 700, or the paper's test sizes)")
    c.add_argument("--starts", type=int, default=1, help="1 (fixed start) or 8")
    c.add_argument("--seed", type=int)
    g = c.add_mutually_exclusive_group()
    g.add_argument("--test", action="store_true", help="held-out test goals with oracle trajectories")
    g.add_argument("--general", action="store_true", help="E6: held-out starts and off-arc goals")
    c.add_argument("--local", action="store_true", help="run in this process (no services needed)")
    c.add_argument("--sims", type=int, default=1, help="with --local: sims in this process")
    c.set_defaults(fn=cmd_babble)

    args = p.parse_args(argv)
    try:
        cfg = load_config(args)
    except ValueError as e:
        print(f"reach: configuration error: {e}", file=sys.stderr)
        return 2
    return args.fn(args, cfg)


if __name__ == "__main__":
    sys.exit(main())
