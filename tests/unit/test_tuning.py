"""The choice procedure on the validation goals (shared/evaluation/tuning.py): issue 10, defect 3."""

from __future__ import annotations

import math

import pytest

from reach.shared.evaluation import tuning


def test_one_at_a_time_finds_each_parameters_best_in_one_pass_scoring_each_setting_once():
    calls = []

    def score(s):
        calls.append(s)
        return (s["a"] - 2) ** 2 + (s["b"] - 30) ** 2 + (math.nan if s["a"] == 9 else 0.0)

    out = tuning.one_at_a_time({"a": 1, "b": 10}, {"a": (0, 1, 2, 9), "b": (10, 30, 50)}, score)
    assert out["choice"] == {"a": 2, "b": 30} and out["score"] == 0.0
    assert len(calls) == len({tuple(sorted(c.items())) for c in calls}) == 1 + 3 + 2
    assert out["trials"][0]["settings"] == {"a": 1, "b": 10}


def test_ties_keep_the_current_value_and_a_missing_base_is_an_error():
    out = tuning.one_at_a_time({"a": 1}, {"a": (0, 1, 2)}, lambda s: 1.0)
    assert out["choice"] == {"a": 1}
    with pytest.raises(ValueError):
        tuning.one_at_a_time({}, {"a": (1,)}, lambda s: 0.0)


def test_seed_roles_name_three_seeds():
    roles = tuning.seed_roles(1, 1001, 3001)
    assert [r["seed"] for r in roles] == [1, 1001, 3001] and "never looked at" in roles[2]["role"]


def test_the_plan_grid_contains_the_defaults():
    from reach.shared.config import PlanConf
    p = PlanConf()
    for k, values in tuning.PLAN_GRID.items():
        assert getattr(p, k) in values, k


def test_an_obstacle_reach_succeeds_only_reached_without_contact_within_2_cm():
    ok = dict(reached=True, collided=False, distance_m=0.02)
    assert tuning.obstacle_success(ok)
    assert not tuning.obstacle_success(dict(ok, reached=False))
    assert not tuning.obstacle_success(dict(ok, collided=True))
    assert not tuning.obstacle_success(dict(ok, collided=None, distance_m=None))  # no plan: nothing executed
    assert not tuning.obstacle_success(dict(ok, distance_m=0.0201))


def test_the_clearance_with_most_successes_wins_and_a_tie_goes_to_the_smaller():
    def recs(c, outcomes, scene="box"):
        # outcomes: (reached, collided, distance m) per reach
        return [dict(clearance=c, scene=scene, reached=r, collided=k, distance_m=d) for r, k, d in outcomes]

    good, touch, far, fail = (True, False, 0.01), (True, True, 0.01), (True, False, 0.05), (False, None, None)
    rows = (recs(0.0, [good, touch, touch, good]) + recs(0.03, [good, good, good, fail])
            + recs(0.05, [good, good, good, far]) + recs(0.08, [fail, fail, good, good], "wall"))
    out = tuning.clearance_choice(rows)
    assert out["choice"] == 0.03 and out["score"] == 0.75  # 0.05 ties at 3 of 4: the smaller stays
    t = {x["clearance"]: x for x in out["trials"]}
    assert [x["clearance"] for x in out["trials"]] == [0.0, 0.03, 0.05, 0.08]
    assert t[0.0]["success"] == 0.5 and t[0.0]["collided"] == 0.5 and t[0.0]["reached"] == 1.0
    assert t[0.03]["collided"] == 0.0 and t[0.03]["reached"] == 0.75  # collided over the executed reaches
    assert t[0.08]["n"] == 4 and t[0.08]["success"] == 0.5
    # the order of the records does not matter, and the tie still goes to the smaller clearance
    assert tuning.clearance_choice(rows[::-1])["choice"] == 0.03
    with pytest.raises(ValueError):
        tuning.clearance_choice([])


def test_the_clearance_grid_holds_the_default_and_the_earlier_value():
    from reach.shared.config import PlanConf
    assert PlanConf().hand_clearance in tuning.CLEARANCE_GRID and 0.03 in tuning.CLEARANCE_GRID
    assert list(tuning.CLEARANCE_GRID) == sorted(tuning.CLEARANCE_GRID)


def _reach(scene, pair, c, reached, collided, d=0.005):
    return dict(scene=scene, pair=pair, clearance=c, reached=reached, collided=collided, distance_m=d)


def test_a_ladder_uses_the_first_clearance_that_reaches_and_the_best_ladder_wins():
    recs = [  # pair 0: 0.05 reaches without contact; pair 1: 0.05 fails, 0.03 collides, 0.01 reaches clean
        _reach("box", 0, 0.05, True, False), _reach("box", 0, 0.03, True, True), _reach("box", 0, 0.01, True, True),
        _reach("box", 1, 0.05, False, None, None), _reach("box", 1, 0.03, True, True), _reach("box", 1, 0.01, True, False),
    ]
    out = tuning.ladder_outcome(recs, [0.05, 0.03])
    assert [(r["pair"], r["clearance"]) for r in out] == [(0, 0.05), (1, 0.03)]
    out = tuning.ladder_outcome(recs, [0.05])  # nothing reaches: the last clearance's record stands
    assert out[1]["clearance"] == 0.05 and not out[1]["reached"]
    # the same pairs on a second model (tune --seeds): each seed's pair is a reach of its own
    two = [dict(r, seed=1) for r in recs] + [dict(r, seed=2, reached=not r["reached"]) for r in recs]
    out = tuning.ladder_outcome(two, [0.05, 0.03])
    assert [(r["seed"], r["pair"], r["clearance"]) for r in out] == [(1, 0, 0.05), (1, 1, 0.03), (2, 0, 0.03),
                                                                        (2, 1, 0.05)]
    c = tuning.ladder_choice(recs, (0.01, 0.03, 0.05))
    assert c["choice"] == [0.05, 0.01] and c["score"] == 1.0  # both pairs clean; no single clearance does it
    singles = {t["ladder"][0]: t["success"] for t in c["trials"] if len(t["ladder"]) == 1}
    assert singles == {0.05: 0.5, 0.03: 0.0, 0.01: 0.5}
    assert tuning.ladder_settings([0.05, 0.01]) == ["plan.hand_clearance=0.01", "plan.clearance_ladder=[0.05]"]


def test_the_clearance_page_is_generated_from_its_records():
    from reach.services.evaluator import clearance_page
    assert (clearance_page.DOCS / "hand_clearance.md").read_text() == clearance_page.page(*clearance_page.load())


def test_the_error_ladder_that_collides_least_within_the_slack_of_the_most_successes_wins():
    def recs(k, outcomes):
        # outcomes: (reached, collided, distance m) per reach, 100 reaches
        return [dict(error_ladder=list(k), scene="box", reached=r, collided=c, distance_m=d) for r, c, d in outcomes]

    good, touch, fail = (True, False, 0.01), (True, True, 0.01), (False, None, None)
    rows = (recs((), [good] * 80 + [touch] * 10 + [fail] * 10)            # 80 % success, 10 of 90 executed collided
            + recs((0.5,), [good] * 79 + [touch] * 2 + [fail] * 19)       # 79 %: within 1 %, 2 of 81 collided
            + recs((1.0,), [good] * 75 + [fail] * 25)                     # no collision, but 5 % fewer successes
            + recs((0.5, 0.25), [good] * 79 + [touch] * 2 + [fail] * 19))  # as (0.5,): the one listed first stays
    out = tuning.error_choice(rows)
    assert out["choice"] == [0.5] and out["score"] == 0.79
    t = {tuple(x["error_ladder"]): x for x in out["trials"]}
    assert t[()]["collided"] == pytest.approx(10 / 90) and t[(1.0,)]["collided"] == 0.0
    assert tuning.error_choice(rows, slack=0.0)["choice"] == []  # no slack: the most successes alone
    assert tuning.error_choice(rows, slack=0.05)["choice"] == [1.0]
    assert () in tuning.ERROR_GRID and all(list(k) == sorted(k, reverse=True) for k in tuning.ERROR_GRID)
    with pytest.raises(ValueError):
        tuning.error_choice([])


def test_e8_s_decoder_body_ladders_are_the_stored_tunes_and_the_readme_cites_their_shares():
    """The stored tunes on the decoder's body (planner: E8 runs them; planner-arm ran them until the
    forward body, obstacle_scenes.ARM_LADDER_M), their choices by the rule and the shares cited."""
    from pathlib import Path
    from reach.services.evaluator import clearance_page
    from reach.shared.evaluation import obstacle_scenes as o
    *_, H, A = clearance_page.load()  # the last two: the error tunes (planner, planner-arm)
    readme = " ".join((Path(__file__).resolve().parents[2] / "README.md").read_text().split())
    # obstacle_scenes' comment on the choice, its "# " folded away
    comment = " ".join(" ".join(line.strip().lstrip("#").split()) for line in Path(o.__file__).read_text().splitlines()
                       if line.strip().startswith("#"))
    for r, ladder, error in ((H, [*o.HAND_LADDER_M, o.HAND_CLEARANCE_M], o.HAND_ERROR_LADDER),
                             (A, [*o.ARM_LADDER_M, o.ARM_CLEARANCE_M], o.ARM_ERROR_LADDER)):
        e = r["error_ladder"]
        assert e["ladder"] == ladder and e["choice"] == list(error)
        # the recorded trials give the recorded choice by the rule: fewest collided within the slack
        top = max(t["success"] for t in e["trials"])
        near = [t for t in e["trials"] if t["success"] >= top - tuning.SUCCESS_SLACK - 1e-9]
        assert min(near, key=lambda t: t["collided"])["error_ladder"] == e["choice"]
        t0, t = (next(x for x in e["trials"] if x["error_ladder"] == k) for k in ([], e["choice"]))
        shares = (f"{100 * t0['success']:.1f}", f"{100 * t['success']:.1f}", f"{100 * t0['collided']:.1f}",
                  f"{100 * t['collided']:.1f}")
        assert ("successes rose from {} to {} % and its collisions fell from {} to {} %".format(*shares) in readme
                or "{} -> {} % and {} -> {} %".format(*shares) in readme), shares
        assert ("successes {} -> {} %, collided {} -> {} %".format(*shares) in comment
                or "{} -> {} %, {} -> {} %".format(*shares) in comment), shares


@pytest.mark.parametrize("record,current", [("tune-arm-forward-pooled.json", False), ("tune-arm-palm-pooled.json", True)])
def test_e8_planner_arm_ran_what_the_tunes_on_the_forward_body_chose_and_the_pages_cite_them(record, current):
    """obstacle_scenes: the ladders of the pooled tunes on the forward body, with one palm layer
    (E8's planner-arm until the two layers) and with two (ARM_SETTINGS now), whose fixed settings held
    that body (and palm); each choice is the rule's; the shares its comment and
    docs/measurements/forward_model.md give are the record's."""
    import json
    from pathlib import Path
    from reach.shared.evaluation import obstacle_scenes as o
    root = Path(__file__).resolve().parents[2]
    rec = json.loads((root / "docs" / "measurements" / record).read_text())
    ladder, error = (o.ARM_PALM_LADDER_M, o.ARM_PALM_ERROR_LADDER) if current else \
        (o.ARM_FORWARD_LADDER_M, o.ARM_FORWARD_ERROR_LADDER)
    assert set(o.FORWARD_SETTINGS) <= set(rec["setup"]["fixed"]) and rec["setup"]["babble_seeds"] == [1, 2, 3]
    assert (set(o.PALM_SETTINGS) <= set(rec["setup"]["fixed"])) == current
    assert rec["ladder"]["choice"] == [*ladder, o.ARM_CLEARANCE_M]
    assert rec["error_ladder"]["choice"] == list(error)
    assert rec["error_ladder"]["ladder"] == rec["ladder"]["choice"]  # the error stage ran on the chosen ladder
    lad = rec["ladder"]["trials"]  # the ladder stage's rule: the most successes, ties to the shorter, then the first
    best = max(round(t["success"], 9) for t in lad)
    assert next(t for t in lad if round(t["success"], 9) == best)["ladder"] == rec["ladder"]["choice"]
    if current:
        assert set(rec["set"]) | set(o.FORWARD_SETTINGS) | set(o.PALM_SETTINGS) <= set(o.ARM_SETTINGS)
    e = rec["error_ladder"]
    top = max(t["success"] for t in e["trials"])
    near = [t for t in e["trials"] if t["success"] >= top - tuning.SUCCESS_SLACK - 1e-9]
    assert min(near, key=lambda t: t["collided"])["error_ladder"] == e["choice"]  # the rule gives the choice
    t = next(x for x in e["trials"] if x["error_ladder"] == e["choice"])
    shares = f"{100 * t['success']:.1f} % of its 900 validation reaches succeeded and {100 * t['collided']:.1f} %"
    comment = " ".join(" ".join(line.strip().lstrip("#").split()) for line in Path(o.__file__).read_text().splitlines()
                       if line.strip().startswith("#"))
    assert shares in comment and t["n"] == 900, shares
    page = " ".join((root / "docs" / "measurements" / "forward_model.md").read_text().split())
    assert f"[{', '.join(f'{k:g}' for k in e['choice'])}]: {100 * t['success']:.1f} % success, " \
           f"{100 * t['collided']:.1f} % collided" in page
    decoder = json.loads((root / "docs" / "measurements" / "tune-arm-pooled.json").read_text())  # the column beside it
    d = next(x for x in decoder["error_ladder"]["trials"] if x["error_ladder"] == decoder["error_ladder"]["choice"])
    assert f"[{', '.join(f'{k:g}' for k in d['error_ladder'])}]: {100 * d['success']:.1f} %, " \
           f"{100 * d['collided']:.1f} %" in page
    for r in (rec, decoder):
        for c in r["clearance"]["trials"]:
            if c["clearance"] in (0.0, 0.01):
                assert f"{100 * c['success']:.1f} / {100 * c['collided']:.1f} |" in page, c
