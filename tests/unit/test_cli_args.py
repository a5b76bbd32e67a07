"""The CLI's choices and flags come from the configuration and the registries; bad values are
refused before anything runs, naming section.key."""

import pytest

from conftest import run_cli
from reach.services import cli, commands
from reach.services.common.cli_args import LazyChoices


run = run_cli


@pytest.mark.parametrize("argv, words", [
    (["plan", "--target", "0.4", "0.2", "0.1", "--mode", "magic"], "choose from 'default', 'faithful'"),
    (["learn", "--variant", "wide"], "choose from 'lnr', 'fix', 'par'"),
    (["babble", "--kind", "sometimes"], "choose from 'train', 'test', 'heldout', 'offarc', 'jittered', 'pushed'"),
    (["babble", "--strategy", "zigzag"], "choose from 'paper', 'chained', 'random-start'"),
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
    names = LazyChoices(commands.experiment_names, commands.is_experiment)
    assert all(n in names for n in ("E1", "e1", "E3", "E6", "all")) and "E99" not in names and "E9" in names
    assert list(names)[-3:] == ["E3", "E7", "all"]
