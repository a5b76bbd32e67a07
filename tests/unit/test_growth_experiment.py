"""The growth experiment (E10, issue 11 item 5): the pieces in shared/evaluation/growth.py and the
quick experiment end to end in process (services/evaluator/growth.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from reach.services.evaluator import runner
from reach.services.evaluator.backends import LocalBackend
from reach.services.evaluator.experiments import experiments
from reach.shared import config
from reach.shared.babbling import babble
from reach.shared.body.sim import Sim
from reach.shared.evaluation import growth
from reach.shared.learning.learn import learn, online_update


def test_E10_is_registered_by_name_only_with_quick_and_full_sizes() -> None:
    for quick in (False, True):
        e = experiments(quick)["E10"]
        assert e.variable == "episodes_since_growth" and not e.in_all and e.starts == 8
        assert e.conditions[0] == "before growth" and e.conditions[1] == 0
        assert [e.label(c) for c in e.conditions[:3]] == ["before growth", "0 episodes", e.label(e.conditions[2])]
    assert "E10" not in runner.resolve(["all"], True) and list(runner.resolve(["e10"], True)) == ["E10"]


def test_recovery_is_the_first_checkpoint_within_the_tolerance() -> None:
    eps = [0, 50, 100, 200]
    assert growth.recovery(eps, [3.0, 1.2, 1.05, 1.0], 1.0, 0.1) == 100
    assert growth.recovery(eps, [1.05, 3.0, 3.0, 3.0], 1.0, 0.1) == 0  # growth did not hurt
    assert growth.recovery(eps, [3.0, 2.0, 1.5, 1.11], 1.0, 0.1) is None


def test_rebundled_with_the_configured_tau_is_the_learned_B_and_inf_only_keeps_more_weight() -> None:
    cfg = config.override(config.Config(), ["ae.max_updates=200", "ae.latent_dim=4", "bundle.tau_D=100"])
    q_starts = babble.start_poses(cfg, 8)
    ds = growth.babble_batch(cfg, Sim(cfg), 1, list(range(40)), q_starts)
    model = learn(ds, cfg)
    same = growth.rebundled(model, ds, cfg)
    assert (abs(same.B - model.B)).max() < 1e-6 and same.clock == model.clock
    none = growth.rebundled(model, ds, growth.with_tau(cfg, math.inf))
    assert none.B.nnz == model.B.nnz and (none.B - model.B).min() >= -1e-7 and (none.B - model.B).max() > 0.01
    # babbling on the grown arm: the same postures and joint plans reach elsewhere, and eq. 1 goes on
    gcfg = growth.grown(cfg, 1.1)
    grown = growth.babble_batch(gcfg, Sim(gcfg), 1, list(range(40, 60)), q_starts)
    normal = growth.babble_batch(cfg, Sim(cfg), 1, list(range(40, 60)), q_starts)
    assert np.array_equal(grown.goal, normal.goal) and not np.allclose(grown.q_goal, normal.q_goal)
    after = online_update(model, grown, cfg)
    assert after.clock > model.clock and (abs(after.B - model.B)).max() > 0.01


def test_E10_quick_runs_end_to_end_with_both_arms(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("RERUN", "off")
    cfg = config.load(None, ["ae.max_updates=300"])
    out = tmp_path / "run"
    runner.run(LocalBackend(cfg, tmp_path / "home"), cfg, ["E10"], out, quick=True)
    rep = json.loads((out / "report.json").read_text())["experiments"]["E10"]
    assert {"decay", "no-decay", "short-decay"} <= set(rep["methods"])
    conds = rep["conditions"]
    assert conds[:2] == ["before growth", "0 episodes"] and conds[-1] == "40 episodes"
    cell = {(c["condition"], c["method"]): c for c in rep["table"]}
    for arm in ("decay", "no-decay"):
        # the grown arm misses where the Meka's arm reached: the sim really grew
        assert cell[("0 episodes", arm)]["distance_cm"]["median"] > 1.5 * cell[("before growth", arm)]["distance_cm"]["median"]
        assert all(cell[(c, arm)]["n"] == 20 for c in conds)
    curve_t, rec_t, choice_t, seen_t = rep["tables"]
    assert seen_t["rows"][1][2] > seen_t["rows"][0][2]  # the fixed map sees the grown arm's hand worse
    syn = {r[0]: r for r in curve_t["rows"]}
    col = curve_t["columns"].index("no-decay synapses")
    assert syn[40][col] > syn[0][col]  # online learning on the grown arm added synapses
    rec = {r[0]: r for r in rec_t["rows"]}
    assert rec["no-decay"][1] == "inf" and rec["decay"][1] == cfg.bundle.tau_D
    assert rec["short-decay"][1] in [r[0] for r in choice_t["rows"]]
    assert (out / "figures" / "E10_growth.png").stat().st_size > 10_000
    assert "E10_growth.png" in (out / "report.md").read_text()


def test_E10_refuses_the_service_backend() -> None:
    from reach.services.evaluator.growth import run_growth
    from reach.shared.errors import BadRequest

    class Remote:
        name = "services"

    with pytest.raises(BadRequest, match="--local"):
        run_growth(Remote(), config.Config(), experiments(True)["E10"])


def test_readme_has_the_E10_table_of_the_committed_report() -> None:
    from pathlib import Path
    from reach.services.evaluator.growth import readme_table
    root = Path(__file__).resolve().parents[2]
    report = json.loads((root / "docs/results/E10/report.json").read_text())
    assert readme_table(report) in (root / "README.md").read_text()
