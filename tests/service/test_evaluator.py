"""The evaluator end to end through the real services, and the same numbers in one process."""

import json

import pytest

from reach.services.common.zenoh_io import call, wait_alive
from reach.services.evaluator import runner
from reach.services.evaluator.backends import LocalBackend
from reach.shared.evaluation.scoring import METHODS
from reach.shared.wire import codec, keys

SIZES = {"train": 48, "test": 4}
N_METHODS = len(METHODS)  # every method of scoring.METHODS, rrtconnect included


def rows(path):
    return [json.loads(l) for l in open(path / "results.jsonl")]


@pytest.mark.slow
def test_services_and_local_give_the_same_numbers(procs, session, cfg, tmp_path):
    for i in (0, 1):
        procs.start(f"sim-{i}", "reach.services.sim", "--id", str(i))
    for name in ("babbler", "learner", "planner", "evaluator"):
        procs.start(name, f"reach.services.{name}")
    wait_alive(session, [("sim", "0"), ("sim", "1"), ("babbler", "0"), ("learner", "0"), ("planner", "0"),
                         ("evaluator", "0")], timeout=90)
    metrics = []
    sub = session.declare_subscriber("reach/evaluator/metrics/**", lambda s: metrics.append(str(s.key_expr)))
    out = tmp_path / "svc"
    res = call(session, keys.EVALUATOR_RUN, dict(experiments=["E5"], quick=True, out=str(out), sizes=SIZES,
                                                 conditions=["lnr"]), timeout=900)
    sub.undeclare()
    assert "E5" in res["table"] and (out / "report.md").exists() and (out / "report.json").exists()
    assert any((out / "figures").glob("*.png"))
    assert len(metrics) == SIZES["test"] * N_METHODS and metrics[0].startswith("reach/evaluator/metrics/E5/lnr/")
    local = tmp_path / "local"
    runner.run(LocalBackend(cfg, tmp_path / "home-local"), cfg, ["E5"], local, True, sizes=SIZES, conditions=["lnr"])
    a, b = rows(out), rows(local)
    assert len(a) == len(b) == SIZES["test"] * N_METHODS
    for ra, rb in zip(a, b):
        assert (ra["method"], ra["test"]) == (rb["method"], rb["test"])
        for k in ("distance_m", "norm_jerk", "path_jerk", "steps", "reached"):
            if isinstance(ra[k], float):
                assert ra[k] == pytest.approx(rb[k], rel=1e-9, abs=1e-12), (k, ra, rb)
            else:
                assert ra[k] == rb[k], (k, ra, rb)
    with pytest.raises(codec.RemoteError, match="unknown experiment"):
        call(session, keys.EVALUATOR_RUN, dict(experiments=["E99"]), timeout=30)
