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
from reach.services.evaluator.experiments import ServiceBackend
from reach.services.evaluator.report import main_table
from reach.shared import config
from reach.shared.wire import codec, keys

RUN = codec.Schema(required={"experiments": codec.Any_()},
                   optional={"quick": codec.Scalar(bool), "out": codec.Scalar(str), "sim": codec.Scalar(int, lo=0),
                             "sizes": codec.Schema(optional={"train": codec.Scalar(int, lo=1), "test": codec.Scalar(int, lo=1)}),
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
        names = req["experiments"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or not names:
            raise codec.MessageError("experiments", "expected a non-empty list of names (E1..E6, E3, all)")
        quick = bool(req.get("quick", False))
        try:
            runner.resolve(names, quick)
        except ValueError as e:
            raise codec.MessageError("experiments", str(e)) from None
        out = Path(req.get("out") or runner.default_out(names, quick)).resolve()
        backend = ServiceBackend(self.cfg, self.home, self.port.session, sim=req.get("sim", 0))
        t0 = time.monotonic()

        def progress(stage: str, done: int, total: int) -> None:
            self.port.publish(keys.EVALUATOR_PROGRESS, dict(stage=stage, done=done, total=total), reliable=False)

        def publish(row: dict[str, Any]) -> None:
            self.port.publish(keys.evaluator_metrics(row["experiment"], row["condition"].replace("|", "").replace("'", ""),
                                                     f"{row['test']}/{row['method']}"), row)

        conditions = req.get("conditions")
        if conditions is not None and not isinstance(conditions, list):
            raise codec.MessageError("conditions", "expected a list")
        summary = runner.run(backend, self.cfg, names, out, quick, progress=progress, publish=publish,
                             sizes=req.get("sizes"), conditions=conditions, seeds=req.get("seeds"))
        return dict(out=str(out), seconds=time.monotonic() - t0, table=main_table(summary))
