"""``reach tune`` (services/evaluator/tune.py) end to end in this process on a small model: the
plan's and the corrections' choices come from the validation goals and are recorded with every
trial and the seeds' roles."""

from __future__ import annotations

import numpy as np

from reach.services.evaluator.backends import LocalBackend
from reach.services.evaluator.tune import tune
from reach.shared import config


def test_tune_chooses_corrections_on_the_validation_goals(tmp_path):
    cfg = config.load(None, ["ae.max_updates=300", "correct.budget=3", "correct.k=1024", "plan.goal_radius=0.01"])
    rec = tune(LocalBackend(cfg, tmp_path / "home"), cfg, train=120, validation=12,
               grid={"goal_radius": (0.01, 0.02)}, correct_grid={"budget": (0, 3), "k": (256, 1024)})
    assert [t["settings"] for t in rec["plan"]["trials"]] == [{"goal_radius": 0.01}, {"goal_radius": 0.02}]
    c = rec["correct"]
    assert c["goals"] > 0 and c["configured"] == {"budget": cfg.correct.budget, "k": cfg.correct.k}
    scores = {tuple(sorted(t["settings"].items())): t for t in c["trials"]}
    no_corr = scores[(("budget", 0), ("k", cfg.correct.k))]
    with_corr = scores[(("budget", 3), ("k", cfg.correct.k))]
    assert no_corr["submovements"] == 0 and with_corr["submovements"] > 0
    # submovements shrink the error the main move left; the choice is the best trial
    assert with_corr["score"] < no_corr["score"] and with_corr["median_cm"] < no_corr["median_cm"]
    assert c["choice"]["budget"] == 3 and c["score"] == min(t["score"] for t in c["trials"])
    assert np.isfinite(c["score"])
    assert f"correct.budget={c['choice']['budget']}" in rec["set"]
    assert [s["seed"] for s in rec["seeds"]] == [cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed]


def test_tune_obstacles_scores_the_clearances_on_validation_pairs_of_every_scene(tmp_path):
    from reach.services.evaluator.tune import summary, tune_obstacles
    from reach.shared.evaluation import obstacle_scenes, tuning
    cfg = config.load(None, ["ae.max_updates=300"])
    rec = tune_obstacles(LocalBackend(cfg, tmp_path / "home"), cfg, train=120, validation=120, reaches=2,
                         grid=(0.0, 0.05), error_grid=((), (0.5,)))
    assert rec["setup"]["validation_set"].endswith(f"seed{cfg.babble.validation_seed}")
    assert rec["setup"]["fixed"] and not any("hand_clearance" in f for f in rec["setup"]["fixed"])
    scenes = [s.name for s in obstacle_scenes.SCENES]
    assert {r["scene"] for r in rec["reaches"]} == set(scenes)
    assert len(rec["reaches"]) == 2 * 2 * len(scenes)  # clearances x reaches x scenes
    c = rec["clearance"]
    assert [t["clearance"] for t in c["trials"]] == [0.0, 0.05] and c["choice"] in (0.0, 0.05)
    assert c == {**c, **tuning.clearance_choice(rec["reaches"])}  # the record's choice is the rule's
    lad = rec["ladder"]  # the ladder from the same reaches, which is what `set` applies
    assert lad["choice"] == tuning.ladder_choice(rec["reaches"], (0.0, 0.05))["choice"]
    # then the error ladders with that ladder, every reach planned again as E8 plans it
    e = rec["error_ladder"]
    assert e["ladder"] == lad["choice"] and len(e["reaches"]) == 2 * 2 * len(scenes)  # candidates x reaches x scenes
    assert [t["error_ladder"] for t in e["trials"]] == [[], [0.5]]
    assert e["choice"] == tuning.error_choice(e["reaches"])["choice"]
    assert rec["set"] == tuning.ladder_settings(lad["choice"]) + [f"plan.error_ladder=[{','.join(map(repr, e['choice']))}]"]
    config.override(cfg, rec["set"])  # what `set` says applies
    assert "plan.hand_clearance=" in summary(rec, cfg, tmp_path) and "error ladder" in summary(rec, cfg, tmp_path)


def test_tune_obstacles_pools_the_reaches_of_every_babbling_seed_s_model(tmp_path):
    """--seeds 1,2: one model per seed's babbling, each stage's reaches of both pooled before its choice."""
    from reach.services.evaluator.tune import tune_obstacles
    from reach.shared.evaluation import obstacle_scenes, tuning
    cfg = config.load(None, ["ae.max_updates=300"])
    rec = tune_obstacles(LocalBackend(cfg, tmp_path / "home"), cfg, train=120, validation=120, reaches=2,
                         grid=(0.0, 0.05), error_grid=((), (0.5,)), seeds=(1, 2))
    setup, scenes = rec["setup"], len(obstacle_scenes.SCENES)
    assert setup["babble_seeds"] == [1, 2] and [d[-5:] for d in setup["datasets"]] == ["seed1", "seed2"]
    assert len(set(setup["models"])) == 2 and setup["model"] == setup["models"][0]
    for stage in (rec["reaches"], rec["error_ladder"]["reaches"]):
        assert len(stage) == 2 * 2 * 2 * scenes  # seeds x (clearances | error ladders) x reaches x scenes
        assert sorted({r["seed"] for r in stage}) == [1, 2]
    assert rec["clearance"]["choice"] == tuning.clearance_choice(rec["reaches"])["choice"]  # on the pooled reaches
    assert rec["ladder"]["choice"] == tuning.ladder_choice(rec["reaches"], (0.0, 0.05))["choice"]
    assert rec["error_ladder"]["choice"] == tuning.error_choice(rec["error_ladder"]["reaches"])["choice"]
    n = {t["error_ladder"][0] if t["error_ladder"] else None: t["n"] for t in rec["error_ladder"]["trials"]}
    assert n[None] == n[0.5] == 2 * 2 * scenes  # each trial counts both models' reaches
