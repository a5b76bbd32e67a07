"""The evaluator service (python -m reach.services.evaluator): the paper's experiments through the services.

    reach/evaluator/run       {experiments: ["E1", ..., "E6" | "E3" | "all"], quick?: bool, out?: dir,
                               sizes?: {train, test}, conditions?: [...]}
                              -> {out, seconds, table}   (report.md, report.json, figures/, recording.rrd)
    reach/evaluator/progress  {stage, done, total}
    reach/evaluator/metrics/<experiment>/<condition>/<test>   one message per method and test goal
It drives the babbler (data and test sets), the learner, the planner and sim 0 over Zenoh.
"""

from __future__ import annotations

import time
from pathlib import Path

from reach.services.common.cli_args import service_main
from reach.services.common.supervise import home_dir
from reach.services.common.zenoh_io import Service
from reach.services.evaluator import runner
from reach.services.evaluator.experiments import ServiceBackend
from reach.services.evaluator.report import main_table
from reach.shared.wire import codec, keys

RUN = codec.Schema(required={"experiments": codec.Any_()},
                   optional={"quick": codec.Scalar(bool), "out": codec.Scalar(str), "sim": codec.Scalar(int, lo=0),
                             "sizes": codec.Schema(optional={"train": codec.Scalar(int, lo=1), "test": codec.Scalar(int, lo=1)}),
                             "conditions": codec.Any_()})


def build(cfg) -> Service:
    svc = Service(cfg, "evaluator")
    home = home_dir(cfg)

    def run(req: dict) -> dict:
        names = req["experiments"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or not names:
            raise codec.MessageError("experiments", "expected a non-empty list of names (E1..E6, E3, all)")
        quick = bool(req.get("quick", False))
        try:
            runner.resolve(names, quick)
        except ValueError as e:
            raise codec.MessageError("experiments", str(e)) from None
        out = Path(req.get("out") or runner.default_out(names, quick)).resolve()
        backend = ServiceBackend(cfg, home, svc.session, sim=req.get("sim", 0))
        t0 = time.monotonic()

        def progress(stage: str, done: int, total: int) -> None:
            svc.publish(keys.EVALUATOR_PROGRESS, dict(stage=stage, done=done, total=total), reliable=False)

        def publish(row: dict) -> None:
            svc.publish(keys.evaluator_metrics(row["experiment"], row["condition"].replace("|", "").replace("'", ""),
                                               f"{row['test']}/{row['method']}"), row)

        conditions = req.get("conditions")
        if conditions is not None and not isinstance(conditions, list):
            raise codec.MessageError("conditions", "expected a list")
        summary = runner.run(backend, cfg, names, out, quick, progress=progress, publish=publish,
                             sizes=req.get("sizes"), conditions=conditions)
        return dict(out=str(out), seconds=time.monotonic() - t0, table=main_table(summary))

    svc.handle(keys.EVALUATOR_RUN, RUN, run)
    return svc


def main() -> None:
    service_main("evaluator", "run the paper's experiments", build, torch_threads=1)

if __name__ == "__main__":
    main()
