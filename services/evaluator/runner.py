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
          "nn": (140, 90, 60, 255), "lwlr": (230, 100, 180, 255)}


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
    if names == ["all"]:  # the paper's protocol and E6; the obstacle experiment (E8) runs by its name
        return {k: e for k, e in exps.items() if e.variable != "scene"}
    out = {}
    by_upper = {k.upper(): k for k in exps}  # E3a, E5b: names are case-insensitive
    for n in names:
        key = n.upper()
        if key == "E3":
            out.update({"E3a": exps["E3a"], "E3b": exps["E3b"]})
        elif key in by_upper:
            out[by_upper[key]] = exps[by_upper[key]]
        else:
            raise ValueError(f"unknown experiment {n!r}: one of {', '.join(exps)}, E3, all")
    return out


def default_out(names: list[str], quick: bool) -> Path:
    return Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{'-'.join(names)}{'-quick' if quick else ''}"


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
    rec = None
    if not (env := Env.from_environ()).rerun_off:
        from reach.services.common.viz import Recorder
        rec = Recorder(f"evaluate-{out.name}", out / "recording.rrd", env.rerun_proxy)
    t0 = time.monotonic()
    rows_all: list[dict] = []
    extras: dict[str, dict] = {}
    counter = {"i": 0}
    results = open(out / "results.jsonl", "w")

    def emit(row: dict, arrays: dict) -> None:
        results.write(json.dumps(row) + "\n")
        if publish:
            publish(row)
        if rec is not None and row.get("distance_m") is not None:
            if row["method"] == "planner":
                counter["i"] += 1
            rec.time("test", counter["i"])
            base = f"{row['experiment']}/{row['condition']}"
            m = row["method"]
            rec.scalar(f"metrics/{base}/{m}/distance_cm", 100 * row["distance_m"])
            if row.get("norm_jerk") is not None:  # a failed plan has no jerk (scoring.py)
                rec.scalar(f"metrics/{base}/{m}/norm_jerk", row["norm_jerk"])
            ent = f"world/tests/{base}/{row['test']}"
            rec.point(f"{ent}/target", np.asarray(row["goal"]), (255, 40, 40, 255), 0.006)
            if "_executed" in arrays:
                rec.path3d(f"{ent}/{m}/executed", arrays["_executed"], COLORS.get(m, (128, 128, 128, 255)))
            if "_planned" in arrays:
                rec.path3d(f"{ent}/{m}/planned", arrays["_planned"], COLORS.get(m, (128, 128, 128))[:3] + (120,), 0.002)

    seed_list = [int(x) for x in seeds] if seeds else [cfg.babble.seed]
    for name, exp in exps.items():
        extras[name] = {}
        for seed in seed_list:
            cfg_s = cfg if seed == cfg.babble.seed else config.override(cfg, [f"babble.seed={seed}"])

            def emit_s(row: dict, arrays: dict, seed: int = seed) -> None:
                row["babble_seed"] = seed
                emit(row, arrays)

            rows, extra = X.run_experiment(backend, cfg_s, exp, progress=progress, emit=emit_s)
            rows_all += rows
            extras[name].update(extra if len(seed_list) == 1 else
                                {f"{c} (seed {seed})": v for c, v in extra.items()})
    results.close()
    run_info = dict(started=time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(time.time() - (time.monotonic() - t0))),
                    seconds=round(time.monotonic() - t0, 1), backend=backend.name, quick=quick,
                    experiments=list(exps), config=to_dict(cfg), babble_seeds=seed_list,
                    seeds=tuning.seed_roles(cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed))
    summary = write_report(rows_all, out, X.meta_for(exps, extras, run_info))
    if rec is not None:
        rec.close()
    (out / "summary.txt").write_text(main_table(summary))
    return summary


