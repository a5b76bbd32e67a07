"""The evaluator's rerun recording, read back with rerun's chunk reader: one entity per
condition / method / kind (never per test goal), the arm at every sample, the map activity on
plan_step, the babbling on babble, the metrics named by experiment, condition and method (a
scatter on test and a static distribution), a blueprint, and a size that grows with the data, not
with entities."""

from types import SimpleNamespace

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from reach.services.common.viz import Recorder  # noqa: E402
from reach.services.evaluator import recording  # noqa: E402
from reach.shared import config  # noqa: E402
from reach.shared.babbling import babble  # noqa: E402

METHODS = ("planner", "faithful", "oracle", "replay")
CONDS = ["on-arc", "held-out starts"]


def read_rrd(path) -> dict[str, dict]:
    """entity -> {rows, timelines, static, columns: {column name: last row's value}}."""
    out: dict[str, dict] = {}
    for ch in rr.chunk.RrdReader(str(path)).stream().to_chunks():
        e = out.setdefault(str(ch.entity_path), dict(rows=0, timelines=set(), static=False, columns={}))
        e["rows"] += ch.num_rows
        e["timelines"] |= set(ch.timeline_names)
        e["static"] |= ch.is_static
        if ch.is_static:  # the static values (a bar chart, a note), by column name
            batch = ch.to_record_batch()
            e["columns"].update({n: batch.column(n)[batch.num_rows - 1].as_py() for n in batch.schema.names})
    return out


def column(ent: dict, suffix: str):
    """The value of the static column whose name ends with ``suffix`` (e.g. "BarChart:values")."""
    hits = [v for n, v in ent["columns"].items() if n.endswith(suffix)]
    assert len(hits) == 1, (suffix, list(ent["columns"]))
    return hits[0]


def fake_plan(rng, n_conn=500, waves=12):
    """A planner and a recorded default-mode ReachPlan shaped like the real ones (hand in m)."""
    connected = np.sort(rng.choice(5000, n_conn, replace=False))
    model = SimpleNamespace(connected=connected, hand=rng.uniform(0.2, 0.5, (n_conn, 3)).astype(np.float32),
                            body_error=rng.uniform(0.0, 0.08, n_conn).astype(np.float32))
    trace = [(w, connected[w * 30:(w + 1) * 30], np.full(30, 1 - w / 20)) for w in range(waves)]
    rp = SimpleNamespace(result=SimpleNamespace(beta_trace=trace), mode="default", goal_neurons=connected[:5],
                         start_neuron=int(connected[-1]), neurons=connected[::50], steps=waves,
                         predicted_hand=rng.uniform(0.2, 0.5, (40, 3)))
    return SimpleNamespace(model=model), rp


def run_recording(path, n_tests: int, rng) -> None:
    cfg = config.load()
    rec = Recorder("t", path)
    view = recording.EvalRecording(rec, {"E6": CONDS}, METHODS)
    view.scene(cfg, 8)
    q0 = babble.start_poses(cfg, 8)
    for cond in CONDS:
        for k in range(n_tests):
            goal = rng.uniform(0.3, 0.5, 3)
            for m in METHODS:
                row = dict(experiment="E6", condition=cond, method=m, test=k, goal=goal.tolist(),
                           distance_m=float(rng.uniform(0, 0.05)), norm_jerk=float(rng.uniform(0, 0.01)))
                T = 60
                arrays = dict(_executed=rng.uniform(0.2, 0.5, (T, 3)))
                if m in ("planner", "faithful"):
                    arrays["_planned"] = rng.uniform(0.2, 0.5, (T, 3))
                if m == "planner":
                    arrays["_q"] = q0[k % 8] + np.linspace(0, 0.3, T)[:, None]
                    if k == 0:
                        arrays["_recorded"] = fake_plan(rng)
                view.reach(row, arrays)
    ds = SimpleNamespace(n_episodes=50, episode_hand=lambda k: rng.uniform(0.2, 0.5, (80, 3)))
    view.babble("train-s8-n50-seed1", ds)
    view.close()


def test_recording_reads_back_with_its_entities_timelines_and_blueprint(tmp_path):
    path = tmp_path / "recording.rrd"
    run_recording(path, 6, np.random.default_rng(0))
    ents = read_rrd(path)
    for cond in ("on-arc", "held-out\\ starts"):  # rerun escapes the space
        base = f"/world/tests/E6/{cond}"
        assert ents[f"{base}/target"]["rows"] >= 6
        for m in METHODS:
            assert f"{base}/{m}/executed" in ents
            assert {"test"} <= ents[f"{base}/{m}/executed"]["timelines"]
            for metric in ("distance_cm", "norm_jerk"):
                assert f"/metrics/E6/{cond}/{m}/{metric}" in ents
                hist = ents[f"/metrics/E6/{cond}/{m}/{metric}_hist"]  # the distribution: static
                assert hist["static"] and not hist["timelines"], hist
        assert f"{base}/planner/planned" in ents and f"{base}/faithful/planned" in ents
        arm = ents[f"{base}/planner/arm"]
        assert arm["rows"] == 6 * 60 and {"test", "sample"} <= arm["timelines"]  # every sample of each reach
    # one entity per condition / method / kind: nothing per test goal
    assert not [e for e in ents if e.rsplit("/", 1)[-1].isdigit()]
    for e in ("/world/scene/arc", "/world/scene/starts", "/world/scene/start_arms", "/world/scene/torso"):
        assert ents[e]["static"], e
    for e in ("/world/map/beta", "/world/map/front", "/world/map/path", "/world/map/neurons", "/world/map/body_error"):
        assert e in ents, e
    assert {"plan", "plan_step"} <= ents["/world/map/beta"]["timelines"]
    assert {"plan", "plan_step"} <= ents["/world/map/front"]["timelines"]
    assert ents["/world/babble/train-s8-n50-seed1"]["rows"] == 50
    assert "babble" in ents["/world/babble/train-s8-n50-seed1"]["timelines"]
    # the test rows after a recorded plan do not carry the plan's timelines
    assert "plan" not in ents["/world/tests/E6/on-arc/oracle/executed"]["timelines"]
    reader = rr.chunk.RrdReader(str(path))
    assert ents["/metrics/E6/histograms"]["static"]
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    # the time panel opens on the test timeline, paused (a file plays from its start otherwise)
    panel = {}
    for ch in reader.stream(store=reader.blueprints()[0]).to_chunks():
        if str(ch.entity_path) == "/time_panel":
            batch = ch.to_record_batch()
            panel.update({n.split(":")[-1]: batch.column(n)[0].as_py() for n in batch.schema.names
                          if n.startswith("TimePanelBlueprint:")})
    from rerun.blueprint.components import PlayState
    assert panel == {"timeline": ["test"], "play_state": [PlayState.Paused.value]}, panel


def test_size_grows_with_the_data_not_with_entities(tmp_path):
    """Per test goal (4 methods, 60-sample paths, the arm) the file grows by a few kB; 20 tests
    per condition stay far below the quick E6's 4.5 MB of one entity per test goal."""
    small, large = tmp_path / "small.rrd", tmp_path / "large.rrd"
    run_recording(small, 5, np.random.default_rng(1))
    run_recording(large, 25, np.random.default_rng(1))
    per_test = (large.stat().st_size - small.stat().st_size) / (2 * 20)
    assert per_test < 8_000, per_test
    assert large.stat().st_size < 1_000_000
    assert len(read_rrd(large)) == len(read_rrd(small))


def test_distributions_are_shares_of_the_test_goals_in_shared_log_bins(tmp_path):
    """Each condition / method's bars add up to 100 % of its test goals; the methods of an
    experiment share the bins (the same abscissae, shifted by one bar each); the note names them."""
    path = tmp_path / "recording.rrd"
    run_recording(path, 6, np.random.default_rng(2))
    ents = read_rrd(path)
    bars = {}
    for m in METHODS:
        hist = ents[f"/metrics/E6/on-arc/{m}/distance_cm_hist"]
        values = np.asarray(column(hist, "BarChart:values")[0]["buffer"], dtype=float)  # a tensor
        assert abs(values.sum() - 100.0) < 1e-3, values
        bars[m] = np.asarray(column(hist, "BarChart:abscissa")[0]["buffer"], dtype=float)
        assert len(column(hist, "BarChart:widths")) == len(values)
    step = bars["faithful"] - bars["planner"]
    assert np.allclose(step, step[0]) and step[0] > 0
    assert np.allclose(bars["oracle"] - bars["faithful"], step)
    note = column(ents["/metrics/E6/histograms"], "TextDocument:text")[0]
    assert "distance_cm" in note and "norm_jerk" in note and "on-arc" in note


def test_only_the_first_tests_of_a_condition_are_drawn_but_every_test_is_in_the_distributions(tmp_path, monkeypatch):
    monkeypatch.setattr(recording, "DRAWN_TESTS", 3)
    path = tmp_path / "recording.rrd"
    run_recording(path, 7, np.random.default_rng(3))
    ents = read_rrd(path)
    for m in METHODS:
        assert ents[f"/metrics/E6/on-arc/{m}/distance_cm"]["rows"] == 3 + 1  # the drawn tests and its static style
        assert ents[f"/world/tests/E6/on-arc/{m}/executed"]["rows"] == 3
    # the distribution holds all 7: every method's bars add up to 100 % of them (7 goals: multiples of 1/7)
    hist = ents["/metrics/E6/on-arc/planner/distance_cm_hist"]
    values = np.asarray(column(hist, "BarChart:values")[0]["buffer"], dtype=float)
    assert abs(values.sum() - 100.0) < 1e-3
    assert np.allclose(values * 7 / 100, np.round(values * 7 / 100), atol=1e-4) and (values > 0).any()
