"""What the report shows a reader: no direction across unordered conditions (E6's test sets),
zeros on a log axis drawn at 0 and counted (not clipped to a floor that looks like data), x
labels in words, quartiles in the against-y figures, the configuration as loadable TOML."""

from __future__ import annotations

import tomllib

import numpy as np

from test_report import synthetic_results

TEST_SETS = ["on-arc", "held-out starts", "off-arc goals"]


def e6_rows() -> list[dict]:
    """The E3a synthetic rows relabelled as E6's test sets (the planted distance trend stays)."""
    rows = synthetic_results()
    names = dict(zip(["phi=1", "phi=3", "phi=6"], TEST_SETS))
    for r in rows:
        r.update(experiment="E6", condition=names[r["condition"]])
    return rows


def test_unordered_conditions_get_no_increasing_or_decreasing(tmp_path):
    from reach.services.evaluator import report
    from reach.shared import config
    meta = {"experiments": {"E6": {"title": "Generalization", "variable": "test_set", "conditions": TEST_SETS,
                                   "trend": "not in the paper", "expect": {}}},
            "run": {"quick": True, "config": config.to_dict(config.load())}}
    summary = report.write_report(e6_rows(), tmp_path, meta)
    trends = [t for tr in summary["experiments"]["E6"]["trends"].values() for t in tr.values()]
    assert trends and all(t["direction"] in ("differs", "flat") and t["monotonic"] is None for t in trends)
    assert any(t["direction"] == "differs" for t in trends)  # the planted difference is found
    md = (tmp_path / "report.md").read_text()
    section = md[md.index("## E6"):]
    note = "no increasing / decreasing: the conditions have no order"
    assert note in section
    section = section.replace(note, "")
    assert "increasing" not in section and "decreasing" not in section
    assert "Variable: **test set**" in section


def test_ordered_conditions_keep_their_direction(tmp_path):
    from reach.services.evaluator import report
    from test_report import synthetic_meta
    summary = report.write_report(synthetic_results(), tmp_path, synthetic_meta("decreasing"))
    t = summary["experiments"]["E3a"]["trends"]["planner"]["distance"]
    assert t["direction"] == "decreasing" and t["monotonic"]


def test_the_configuration_is_toml_that_loads(tmp_path):
    from reach.services.evaluator import report
    from reach.shared import config
    cfg = config.load(None, ["bundle.phi=6", "plan.mode=faithful"])
    meta = {"experiments": {}, "run": {"quick": True, "config": config.to_dict(cfg)}}
    report.write_report(e6_rows(), tmp_path, meta)
    md = (tmp_path / "report.md").read_text()
    assert "- config: {" not in md
    text = md.split("```toml\n", 1)[1].split("```", 1)[0]
    assert tomllib.loads(text)["bundle"]["phi"] == 6
    (tmp_path / "run.toml").write_text(text)
    assert config.load(tmp_path / "run.toml") == cfg


def test_zeros_on_a_log_axis_sit_at_zero_and_are_counted():
    import matplotlib.pyplot as plt

    from reach.services.evaluator import figures
    rng = np.random.default_rng(0)
    data = {("a", "planner"): np.r_[np.zeros(7), rng.lognormal(-6, 1, 33)],
            ("a", "oracle"): rng.lognormal(-10, 1, 40)}
    fig, ax = plt.subplots()
    log = figures._box_panel(ax, ["a"], ["planner", "oracle"], data, "norm jerk", "t")
    assert log and ax.get_yscale() == "symlog" and ax.get_ylim()[0] == 0
    texts = [t.get_text() for t in ax.texts]
    assert "7/40\n= 0" in texts
    # the lowest whisker end is a real value (0 here), never a clipped floor
    lows = [min(line.get_ydata()) for line in ax.lines]
    assert min(lows) == 0
    plt.close(fig)


def test_x_labels_are_words():
    from reach.services.evaluator import figures
    assert figures.variable_label("test_set") == "test set"
    assert figures.variable_label("train_size").startswith("training trajectories")
    assert figures.variable_label("bundle.phi") == "bundle width φ"
    assert figures.variable_label("something.else") == "something.else"


def test_obstacle_scenes_get_no_direction_either(tmp_path):
    """E8's scenes are categories too: no increasing / decreasing across them."""
    from reach.services.evaluator import report
    from reach.shared import config
    rows = e6_rows()
    for r in rows:
        r["experiment"] = "E8"
    meta = {"experiments": {"E8": {"title": "Obstacles", "variable": "scene", "conditions": TEST_SETS,
                                   "trend": "not in the paper", "expect": {}}},
            "run": {"quick": True, "config": config.to_dict(config.load())}}
    summary = report.write_report(rows, tmp_path, meta)
    trends = [t for tr in summary["experiments"]["E8"]["trends"].values() for t in tr.values()]
    assert trends and all(t["direction"] in ("differs", "flat") for t in trends)
