"""The evaluator service: the paper's experiments through the services.

    reach/evaluator/run       {experiments: ["E1", ..., "E6" | "E3" | "all"], quick?: bool, out?: dir,
                               sizes?: {train, test}, conditions?: [...], seeds?: [int, ...]}
                              -> {out, seconds, table}   (report.md, report.json, figures/, recording.rrd)
    reach/evaluator/progress  {stage, done, total}
    reach/evaluator/metrics/<experiment>/<condition>/<test>/<method>   one message per method and test goal
It drives the babbler (data and test sets), the learner, the planner and sim 0 over Zenoh.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from reach.services.common.service import Port, Service
from reach.services.common.supervise import home_dir
from reach.services.evaluator import runner
from reach.services.evaluator.backends import ServiceBackend
from reach.services.evaluator.report import main_table
from reach.services.evaluator.requests import MAX_EPISODES, check_run
from reach.shared import config
from reach.shared.wire import codec, keys

RUN = codec.Schema(required={"experiments": codec.Any_()},
                   optional={"quick": codec.Scalar(bool), "out": codec.Scalar(str), "sim": codec.Scalar(int, lo=0),
                             "sizes": codec.Schema(optional={"train": codec.Scalar(int, lo=1, hi=MAX_EPISODES),
                                                             "test": codec.Scalar(int, lo=1, hi=MAX_EPISODES)}),
                             "conditions": codec.Any_(), "seeds": codec.Any_()})


class EvaluatorService(Service):
    name = "evaluator"
    description = "run the paper's experiments"
    torch_threads = 1

    @classmethod
    def queryables(cls, instance: str) -> dict[str, tuple[codec.Schema, str]]:
        return {keys.EVALUATOR_RUN: (RUN, "run")}

    @classmethod
    def publishes(cls, instance: str) -> dict[str, str]:
        return {keys.EVALUATOR_PROGRESS: "{stage, done, total} while experiments run (may drop)",
                keys.evaluator_metrics("<experiment>", "<condition>", "<test>/<method>"):
                    "one result row per method and test goal"}

    def __init__(self, cfg: config.Config, port: Port, instance: str | int = "0") -> None:
        super().__init__(cfg, port, instance)
        self.home = home_dir(cfg)

    def run(self, req: dict[str, Any]) -> dict[str, Any]:
        r = check_run(self.cfg, req)  # every field, before any work
        names, quick, out = r.names, r.quick, r.out
        backend = ServiceBackend(self.cfg, self.home, self.port.session, sim=req.get("sim", 0))
        t0 = time.monotonic()

        def progress(stage: str, done: int, total: int) -> None:
            self.port.publish(keys.EVALUATOR_PROGRESS, dict(stage=stage, done=done, total=total), reliable=False)

        def publish(row: dict[str, Any]) -> None:
            self.port.publish(keys.evaluator_metrics(row["experiment"], row["condition"].replace("|", "").replace("'", ""),
                                                     f"{row['test']}/{row['method']}"), row)

        summary = runner.run(backend, self.cfg, names, out, quick, progress=progress, publish=publish,
                             sizes=req.get("sizes"), conditions=r.conditions, seeds=r.seeds)
        return dict(out=str(out), seconds=time.monotonic() - t0, table=main_table(summary))
