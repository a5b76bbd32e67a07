"""Run a list of experiments with a backend, write results, the report and a rerun recording."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from reach.services.evaluator import experiments as X
from reach.services.evaluator.report import main_table, write_report
from reach.shared import config
from reach.shared.config import Config, to_dict
from reach.shared.env import Env
from reach.shared.evaluation import tuning

COLORS = {"planner": (40, 160, 40, 255), "faithful": (220, 120, 20, 255), "oracle": (60, 90, 230, 255),
          "replay": (160, 60, 200, 255), "rrtconnect": (120, 120, 120, 255), "faithful-group": (200, 170, 40, 255),
          "nn": (140, 90, 60, 255), "lwlr": (230, 100, 180, 255),
          "corrected": (20, 200, 200, 255), "weighted": (227, 119, 194, 255)}


def resolve(names: list[str], quick: bool, sizes: dict | None = None,
            conditions: list | None = None) -> dict[str, X.Experiment]:
    """The named experiments; ``sizes`` ({train, test}) and ``conditions`` override the defaults."""
    import dataclasses
    out = _resolve(names, quick)
    if sizes or conditions:
        out = {k: dataclasses.replace(e, **(sizes or {}), **({"conditions": conditions} if conditions else {}))
               for k, e in out.items()}
    return out


def _resolve(names: list[str], quick: bool) -> dict[str, X.Experiment]:
    exps = X.experiments(quick)
    if names == ["all"]:  # the paper's protocol and E6; E7-E10 run by their names
        return {k: e for k, e in exps.items() if e.in_all}
    out = {}
    by_upper = {k.upper(): k for k in exps}  # E3a, E5b: names are case-insensitive
    for n in names:
        key = n.upper()
        if key in ("E3", "E7"):  # E3 = E3a + E3b; E7 = E7a + E7b + E7c
            out.update({k: e for k, e in exps.items() if k.upper().startswith(key) and len(k) == 3})
        elif key in by_upper:
            out[by_upper[key]] = exps[by_upper[key]]
        else:
            raise ValueError(f"unknown experiment {n!r}: one of {', '.join(exps)}, E3, E7, all")
    return out


def _log_babbling(view, backend, exp: X.Experiment, cfg: Config) -> None:
    """The experiment's training set on the recording's ``babble`` timeline, read from the store
    (run_experiment has babbled or found it)."""
    from reach.services.babbler.run import RunParams
    from reach.services.common.store import DatasetStore
    name = RunParams.of(cfg, "train", exp.train, exp.starts, cfg.babble.seed).name()
    store = DatasetStore(backend.home, name)
    if (store.root / "dataset.npz").exists():
        view.babble(name, store.load())


def default_out(names: list[str], quick: bool) -> Path:
    return Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{'-'.join(names)}{'-quick' if quick else ''}"


def merge_extra(into: dict[str, Any], extra: dict[str, Any], seed: int | None) -> None:
    """Add one babbling seed's ``extra`` of an experiment (Table I's rows by condition, or the
    experiment's own tables under "_tables") to ``into``; with ``seed`` (several seeds) each row's
    condition, or each table's caption, says which seed it is."""
    for c, v in extra.items():
        if c == "_tables":  # tables computed from this seed's rows: each kept, its caption naming the seed
            into.setdefault("_tables", []).extend(
                v if seed is None else [dict(t, caption=f"{t.get('caption', '')} (babbling seed {seed})") for t in v])
        else:
            into[c if seed is None else f"{c} (seed {seed})"] = v


def run(backend, cfg: Config, names: list[str], out: Path, quick: bool,
        progress: Callable[[str, int, int], None] | None = None,
        publish: Callable[[dict], None] | None = None, sizes: dict | None = None,
        conditions: list | None = None, seeds: list[int] | None = None) -> dict[str, Any]:
    """Run ``names`` (E1..E6, E3, all); write out/{results.jsonl, report.md, report.json, figures/,
    recording.rrd}; return the report summary. seeds: babbling seeds (babble.seed) to run every
    experiment with, one after the other (None: cfg's); every record says its ``babble_seed`` and
    the report gives the spread between seeds."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    exps = resolve(names, quick, sizes, conditions)
    rec = view = None
    if not (env := Env.from_environ()).rerun_off:
        from reach.services.common.viz import Recorder
        from reach.services.evaluator.recording import EvalRecording
        from reach.shared.evaluation.scoring import METHODS
        rec = Recorder(f"evaluate-{out.name}", out / "recording.rrd", env.rerun_proxy)
        view = EvalRecording(rec, {k: [e.label(c) for c in e.conditions] for k, e in exps.items()}, tuple(METHODS))
        view.scene(cfg, max(e.starts for e in exps.values()))
    t0 = time.monotonic()
    rows_all: list[dict] = []
    extras: dict[str, dict] = {}
    results = open(out / "results.jsonl", "w")

    def emit(row: dict, arrays: dict) -> None:
        results.write(json.dumps(row) + "\n")
        if publish:
            publish(row)
        if view is not None:
            view.reach(row, arrays)

    seed_list = [int(x) for x in seeds] if seeds else [cfg.babble.seed]
    for name, exp in exps.items():
        extras[name] = {}
        for seed in seed_list:
            cfg_s = cfg if seed == cfg.babble.seed else config.override(cfg, [f"babble.seed={seed}"])

            def emit_s(row: dict, arrays: dict, seed: int = seed) -> None:
                row["babble_seed"] = seed
                emit(row, arrays)

            rows, extra = X.run_experiment(backend, cfg_s, exp, progress=progress, emit=emit_s)
            if view is not None:
                _log_babbling(view, backend, exp, cfg_s)
            rows_all += rows
            merge_extra(extras[name], extra, seed if len(seed_list) > 1 else None)
    results.close()
    run_info = dict(started=time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(time.time() - (time.monotonic() - t0))),
                    seconds=round(time.monotonic() - t0, 1), backend=backend.name, quick=quick,
                    experiments=list(exps), config=to_dict(cfg), babble_seeds=seed_list,
                    seeds=tuning.seed_roles(cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed))
    summary = write_report(rows_all, out, X.meta_for(exps, extras, run_info))
    if view is not None:
        view.close()
    (out / "summary.txt").write_text(main_table(summary))
    return summary


