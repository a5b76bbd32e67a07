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


@pytest.mark.parametrize("ov, words", [
    (["ae.latent_dim=11"], r"ae\.latent_dim: \|A'\| must lie in 2\.\.10"),
    (["ae.latent_dim=1"], r"ae\.latent_dim:"),
    (["bundle.phi=0"], r"bundle\.phi: must lie in 1\.\.50"),
    (["map.resolution_factor=0"], r"map\.resolution_factor: must lie in 0\.1\.\.20"),
    (["task.dt=0"], r"task\.dt: must be > 0"),
    (["robot.timestep=-1"], r"robot\.timestep: must be > 0"),
    (["plan.max_step=0"], r"plan\.max_step: must lie in 1\.\.100000"),
    (["plan.goal_radius=2"], r"plan\.goal_radius: must lie in"),
    (["plan.mode=magic"], r"plan\.mode: unknown mode 'magic' \(default\|faithful\|faithful-group\|weighted\)"),
    (["bundle.variant=wide"], r"bundle\.variant: unknown variant 'wide' \(lnr\|fix\|par\)"),
    (["map.resolution=hiRes"], r"map\.resolution: unknown Resolution function"),
    (["babble.starts=3"], r"babble\.starts: 1 or 8"),
])
def test_set_rejects_bad_enums_and_bounds_naming_section_key(ov, words):
    with pytest.raises(config.ConfigError, match=words):
        config.load(None, ov)


def test_cli_set_out_of_bounds_names_section_key():
    r = subprocess.run([sys.executable, "-m", "reach.services.cli", "--set", "ae.latent_dim=12", "config"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "ae.latent_dim" in r.stderr and "2..10" in r.stderr


def test_bounds_are_inclusive_and_defaults_fit_them():
    assert config.load(None, ["ae.latent_dim=2"]).ae.latent_dim == 2
    c = config.load(None, ["ae.latent_dim=10", "plan.goal_seed_waves=0", "plan.eta_B=0"])
    assert c.ae.latent_dim == 10 and c.plan.goal_seed_waves == 0
    config.validate(config.Config())


def test_choices_come_from_the_literal_types():
    assert config.choices(config.PlanConf, "mode") == ("default", "faithful", "faithful-group", "weighted")
    assert config.choices(config.BundleConf, "variant") == ("lnr", "fix", "par")
    assert config.choices(config.MapConf, "resolution") == ("medRes",)
    from reach.shared.learning import bundles
    assert bundles.VARIANTS == ("lnr", "fix", "par")
    with pytest.raises(TypeError):
        config.choices(config.PlanConf, "eta_B")


def test_specs_carry_types_bounds_units():
    s = config.specs(config.PlanConf)
    assert list(s) == [f.name for f in config.dataclasses.fields(config.PlanConf)]
    assert (s["goal_radius"].type, s["goal_radius"].lo, s["goal_radius"].hi, s["goal_radius"].unit) == (float, 1e-4, 1.0, "m")
    assert s["max_step"].type is int and s["smooth"].type is bool and s["mode"].type is str
    assert config.specs(config.RobotConf)["kp"].type is tuple and config.specs(config.RobotConf)["kp"].item is float


def test_flag_overrides_and_changed_round_trip():
    flags = dict(latent_dim=5, phi=None, resolution_factor=2.0, variant="fix", dataset="x")
    ov = config.flag_overrides(flags)
    assert ov == ["ae.latent_dim=5", "map.resolution_factor=2.0", "bundle.variant=fix"]
    base = config.load()
    c = config.override(base, ov + ["ae.hidden=[16, 8]", "plan.smooth=false"])
    back = config.changed(base, c, ("ae", "map", "bundle"))
    assert back == ["ae.latent_dim=5", "ae.hidden=[16, 8]", "map.resolution_factor=2.0", "bundle.variant=fix"]
    assert config.override(base, back + ["plan.smooth=false"]) == c


def test_training_validation_and_test_seeds_are_apart():
    """Issue 10, defect 3: parameters are chosen on a validation seed used for nothing else."""
    from reach.shared import config
    cfg = config.Config()
    assert len({cfg.babble.seed, cfg.babble.validation_seed, cfg.babble.test_seed}) == 3
    with pytest.raises(config.ConfigError, match="validation_seed"):
        config.override(cfg, [f"babble.validation_seed={cfg.babble.test_seed}"])
