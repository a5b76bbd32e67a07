"""The CLI's choices and flags come from the configuration and the registries; bad values are
refused before anything runs, naming section.key."""

import pytest

from conftest import run_cli
from reach.services import cli, experiment_commands
from reach.services.common.cli_args import LazyChoices


run = run_cli


@pytest.mark.parametrize("argv, words", [
    (["plan", "--target", "0.4", "0.2", "0.1", "--mode", "magic"], "choose from 'default', 'faithful'"),
    (["learn", "--variant", "wide"], "choose from 'lnr', 'fix', 'par'"),
    (["babble", "--kind", "sometimes"], "choose from 'train', 'test', 'heldout', 'offarc', 'offarc5', 'jittered', 'pushed'"),
    (["babble", "--strategy", "zigzag"], "choose from 'paper', 'chained', 'random-start', 'curious'"),
    (["experiment", "E99"], "invalid choice: 'E99'"),
])
def test_choices_come_from_config_and_registries(capsys, argv, words):
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and words in err


@pytest.mark.parametrize("argv, words", [
    (["learn", "--latent-dim", "11", "--local"], "ae.latent_dim: |A'| must lie in 2..10"),
    (["learn", "--phi", "0", "--local"], "bundle.phi: must lie in 1..50"),
    (["babble", "--starts", "3", "--local"], "babble.starts: 1 or 8"),
    (["--set", "plan.max_step=0", "config"], "plan.max_step: must lie in 1..100000"),
    (["--set", "bundle.variant=wide", "config"], "bundle.variant: unknown variant 'wide'"),
])
def test_out_of_bounds_flags_name_section_key(capsys, argv, words):
    rc, _, err = run(capsys, *argv)
    assert rc == 2 and f"reach: configuration error: {words}" in err


def test_experiment_names_accept_aliases(capsys):
    names = LazyChoices(experiment_commands.experiment_names, experiment_commands.is_experiment)
    assert all(n in names for n in ("E1", "e1", "E3", "E6", "all")) and "E99" not in names and "E9" in names
    assert list(names)[-3:] == ["E3", "E7", "all"]


def test_tune_obstacles_flag_reaches_the_obstacle_choice(capsys, monkeypatch, tmp_path):
    from reach.services.evaluator import tune
    seen = {}

    def fake_run(cfg, home, out, quick, keep_plan=False, obstacles=False, arm=False, seeds=None):
        seen.update(quick=quick, keep_plan=keep_plan, obstacles=obstacles, arm=arm, seeds=seeds)
        return dict(setup=dict(validation_goals=1200, reaches_per_scene=60), set=["plan.hand_clearance=0.02"],
                    clearance=dict(choice=0.02, configured=0.0,
                                   trials=[dict(clearance=0.0, success=0.5), dict(clearance=0.02, success=0.6)]))
    monkeypatch.setattr(tune, "run", fake_run)
    rc, out, _ = run(capsys, "tune", "--obstacles", "--quick", "--out", str(tmp_path / "t"))
    assert rc == 0 and seen == dict(quick=True, keep_plan=False, obstacles=True, arm=False, seeds=None)
    assert "plan.hand_clearance=0.02 m" in out and "--set plan.hand_clearance=0.02" in out and "seed 1001" in out
    rc, out, _ = run(capsys, "tune", "--obstacles", "--arm", "--out", str(tmp_path / "t"))
    assert rc == 0 and seen == dict(quick=False, keep_plan=False, obstacles=True, arm=True, seeds=None)
    rc, out, _ = run(capsys, "tune", "--obstacles", "--arm", "--seeds", "1,2,3", "--out", str(tmp_path / "t"))
    assert rc == 0 and seen == dict(quick=False, keep_plan=False, obstacles=True, arm=True, seeds=[1, 2, 3])
    rc, out, err = run(capsys, "tune", "--seeds", "1,2", "--out", str(tmp_path / "t"))  # the other tunes: one model
    assert "--seeds goes with --obstacles" in str(rc) + out + err


def test_a_margin_out_of_bounds_is_refused_naming_margin(capsys, tmp_path):
    """``reach plan --scene F --margin M`` checks M as a request's margin is, before any planning."""
    scene = tmp_path / "scene.toml"
    scene.write_text('[[obstacles]]\nbox = { centre = [0.4, 0.2, 0.1], half_size = [0.02, 0.02, 0.02] }\n')
    rc, _, err = run(capsys, "plan", "--target", "0.4", "0.3", "0.1", "--scene", str(scene), "--margin", "-0.05")
    assert rc == 2 and "reach: --scene: margin: must be in [0, 0.2] m, got -0.05" in err


def test_reach_plan_prints_the_clearance_and_the_error_ladder_s_multiple_of_a_plan_with_obstacles():
    import numpy as np
    from reach.services.commands import plan_lines
    out = dict(model="m-1", mode="default", reached=True, reason="goal", steps=12, commands=np.zeros((40, 10)),
               timing_ms={"total": 5.0}, predicted_hand=np.zeros((40, 3)))
    assert len(plan_lines(out)) == 2  # no obstacles: nothing about them
    grown = dict(out, n_inhibited=1234, clearance_m=0.01, error_kappa=0.35)
    assert plan_lines(grown)[-1] == ("obstacles: 1234 neurons inhibited at clearance 0.01 m, each neuron's grown by "
                                     "0.35 x its body error (plan.error_ladder)")
    done = dict(grown, error_kappa=0.0, distance_m=0.012, final_hand=np.zeros(3), contacts=3, contact_links=["palm"])
    assert plan_lines(done)[-1] == "obstacles: 1234 neurons inhibited at clearance 0.01 m; executed with 3 contact steps (palm)"
    assert "1.20 cm from the target" in plan_lines(done)[2]
