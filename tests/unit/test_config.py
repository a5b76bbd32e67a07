import json
import subprocess
import sys

import pytest

from reach.shared import config


def test_defaults_hold_the_papers_parameters():
    c = config.load()
    assert (c.plan.eta_B, c.plan.tau_B, c.plan.lam, c.plan.max_step) == (0.1, 1e3, 1e3, 80)
    assert c.bundle.variant == "lnr" and c.map.resolution == "medRes"


def test_toml_then_overrides(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[bundle]\nphi = 6\nvariant = "par"\n[task]\narc_centre = [0.1, 0.2, 0.3]\n')
    c = config.load(f, ["bundle.phi=10", "plan.smooth=false", "robot.kp=[1,2,3,4,5]"])
    assert c.bundle.phi == 10 and c.bundle.variant == "par" and c.task.arc_centre == (0.1, 0.2, 0.3)
    assert c.plan.smooth is False and c.robot.kp == (1.0, 2.0, 3.0, 4.0, 5.0)


@pytest.mark.parametrize("ov, words", [
    (["bundle.width=3"], "unknown key bundle.width"),
    (["nosuch.x=1"], "unknown section"),
    (["bundle.phi=abc"], "expected an integer"),
    (["bundle.variant=wide"], "unknown variant"),
    (["plan.mode=magic"], "unknown mode"),
    (["phi=3"], "section.key=value"),
])
def test_bad_values_are_named(ov, words):
    with pytest.raises(config.ConfigError, match=words):
        config.load(None, ov)


def test_toml_roundtrip(tmp_path):
    c = config.load(None, ["plan.eta_B=0.25", "babble.starts=8"])
    f = tmp_path / "out.toml"
    f.write_text(config.to_toml(c))
    assert config.load(f) == c


def test_cli_prints_whole_config_as_json():
    out = subprocess.run([sys.executable, "-m", "reach.services.cli", "--set", "bundle.phi=6", "config", "--json"],
                         capture_output=True, text=True, check=True).stdout
    data = json.loads(out)
    assert data["bundle"]["phi"] == 6 and data["plan"]["lam"] == 1000.0
    assert len(data["features"]) == 23


def test_training_validation_and_test_seeds_are_apart():
    """Issue 10, defect 3: parameters are chosen on a validation seed used for nothing else."""
    from reach.shared import config
    cfg = config.Config()
    assert len({cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed}) == 3
    with pytest.raises(config.ConfigError, match="validation_seed"):
        config.override(cfg, [f"babble.validation_seed={cfg.babble.test_seed}"])
