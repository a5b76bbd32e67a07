"""The experiment list (services/evaluator/experiments.py, runner.resolve): issue 10."""

from __future__ import annotations

from reach.services.evaluator import runner
from reach.services.evaluator.experiments import experiments
from reach.shared import config


def test_e5b_varies_eta_D_with_e5s_other_settings():
    """Defect 5: faithful and default with eta_D in {1, 0.1, 0.01}, the model otherwise as E5."""
    for quick in (False, True):
        exps = experiments(quick)
        e, e5 = exps["E5b"], exps["E5"]
        assert e.variable == "bundle.eta_D" and e.conditions == [1.0, 0.1, 0.01]
        assert e.fixed == e5.fixed and (e.starts, e.train, e.test) == (e5.starts, e5.train, e5.test)
        assert [e.label(c) for c in e.conditions] == ["eta_D=1.0", "eta_D=0.1", "eta_D=0.01"]
        for c in e.conditions:
            cfg = config.override(config.Config(), e.fixed + [f"{e.variable}={c}"])
            assert cfg.bundle.eta_D == c and cfg.bundle.variant == "lnr"


def test_names_resolve_case_insensitively():
    assert list(runner.resolve(["e5b", "E3a"], True)) == ["E5b", "E3a"]
    assert "E5b" in runner.resolve(["all"], True)
