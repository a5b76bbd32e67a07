"""`reach experiment` and `reach tune`: the paper's experiments in this process or through the
evaluator service, and the parameter choice on the validation goals."""

from __future__ import annotations

import sys

from reach.services.commands import progress_bar, sigterm_exits


def sizes_of(args) -> dict[str, int] | None:
    """--train N / --test N as the runner's sizes (None when neither is given); ValueError below 1."""
    sizes = {k: getattr(args, k) for k in ("train", "test") if getattr(args, k, None) is not None}
    for k, v in sizes.items():
        if v < 1:
            raise ValueError(f"--{k} must be at least 1, got {v}")
    return sizes or None


def seeds_of(args) -> list[int] | None:
    """--seeds 1,2,3 as a list (None when not given)."""
    return [int(x) for x in args.seeds.split(",") if x.strip()] if getattr(args, "seeds", None) else None


def cmd_experiment(args, cfg) -> int:
    from pathlib import Path
    from reach.services.common.supervise import home_dir
    from reach.services.evaluator import runner
    names = args.names
    try:
        runner.resolve(names, args.quick)
        sizes = sizes_of(args)
    except ValueError as e:
        print(f"reach: {e}", file=sys.stderr)
        return 2
    home = home_dir(cfg)
    out = Path(args.out or runner.default_out(names, args.quick)).resolve()
    if args.local:
        from reach.services.evaluator.backends import LocalBackend
        from tqdm import tqdm
        bar = tqdm(total=0, desc="experiments", unit="cond")

        def progress(stage, done, total):
            bar.total, bar.n = total, done
            bar.set_postfix_str(stage)
            bar.refresh()

        summary = runner.run(LocalBackend(cfg, home), cfg, names, out, args.quick, progress=progress,
                             seeds=seeds_of(args), sizes=sizes)
        bar.close()
        from reach.services.evaluator.report import main_table
        table = main_table(summary)
    else:
        table = via_services(cfg, names, out, args.quick, keep_up=args.keep_up, seeds=seeds_of(args), sizes=sizes)
        if table is None:
            return 1
    print(table)
    print(f"report: {out / 'report.md'}\nrecording: {out / 'recording.rrd'} (open with `reach view {out}`)")
    return 0


def experiment_names() -> list[str]:
    """The names `reach experiment` takes: the registry's, E3 (= E3a + E3b), E7 (= E7a + E7b + E7c) and all."""
    from reach.services.evaluator import experiments
    return [*experiments.experiments(False), "E3", "E7", "all"]


def is_experiment(name: str) -> bool:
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
    seeds = seeds_of(args)
    if seeds and not getattr(args, "obstacles", False):
        raise SystemExit("reach tune: --seeds goes with --obstacles (the obstacle tune pools its models' reaches)")
    rec = tune.run(cfg, home_dir(cfg), out, args.quick, args.keep_plan, getattr(args, "obstacles", False),
                   getattr(args, "arm", False), seeds)
    print(tune.summary(rec, cfg, out))
    return 0


def via_services(cfg, names, out, quick, keep_up=False, seeds=None, sizes=None):
    """Run experiments through the evaluator service, bringing the services up if needed."""
    from reach.client import NoService, connect
    from reach.services.common import supervise
    home = supervise.home_dir(cfg)
    started = not supervise.is_up(home)
    if started:
        print("bringing the services up ...", flush=True)
        sigterm_exits()  # so that the finally below brings them down on SIGTERM too
    try:
        if started:  # inside the try: a SIGTERM while they come up brings them down as well
            supervise.up(cfg, sims=2)
        with connect(cfg) as c:
            bar, progress = progress_bar("experiments")
            try:
                return c.experiment(names, quick, str(out), progress=progress, seeds=seeds, sizes=sizes)["table"]
            except NoService as e:
                print(f"reach: {e}", file=sys.stderr)
                return None
            finally:
                bar.close()
    finally:
        if started and not keep_up:
            supervise.down(cfg)
            print("services down", flush=True)
