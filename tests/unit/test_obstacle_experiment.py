"""The obstacle experiment's data and numbers (shared/evaluation/obstacle_scenes.py,
obstacle_table.py) and its registration (E8)."""

from __future__ import annotations

import numpy as np

from reach.services.evaluator import runner
from reach.shared import config
from reach.shared.babbling import babble, task
from reach.shared.body.collision import CollisionChecker
from reach.shared.evaluation import obstacle_scenes, obstacle_table


def test_five_scenes_each_clear_of_every_babbled_start_but_the_one_it_sits_on():
    cfg = config.load(None, [])
    q = babble.start_poses(cfg, 8)
    assert [s.name for s in obstacle_scenes.SCENES] == ["box", "wall", "pillar", "shelf", "gap"]
    for spec in obstacle_scenes.SCENES:
        scene = spec.scene(cfg)
        assert scene.obstacles and scene.margin == spec.margin
        ok = obstacle_scenes.usable_starts(CollisionChecker(cfg.robot, scene).is_valid, q)
        assert ok.sum() >= 7, (spec.name, ok)


def test_straddling_pairs_cross_the_scene_and_keep_goals_outside_it():
    cfg = config.load(None, [])
    spec = obstacle_scenes.by_name()["box"]
    scene = spec.scene(cfg)
    degs = task.start_degs(cfg, 8)
    goals = task.arc_points(cfg, np.array([-30.0, 8.57, 20.0, 40.0, 0.0]))
    start_id = np.array([7, 0, 0, 1, 2])  # 45 -> -30 across, 0 -> in the box, 0 -> 20 across, ...
    idx = obstacle_scenes.straddling(cfg, spec, degs, start_id, goals, scene)
    assert idx.tolist() == [0, 2, 3]


def test_table_numbers_and_the_time_ratio():
    def row(method, pair, collided, reached, d, ms):
        return dict(condition="box", method=method, pair=pair, collided=collided, reached=reached, distance_m=d,
                    path_length_q=1.0, physical_jerk=2.0, plan_ms=ms)

    rows = [row("planner", 0, False, True, 0.01, 2.0), row("planner", 1, True, True, 0.03, 4.0),
            row("rrtconnect", 0, False, True, 0.0, 40.0), row("rrtconnect", 1, False, True, 0.0, 20.0),
            row("oracle", 0, True, None, 0.0, None), row("oracle", 1, False, None, 0.0, None)]
    c = obstacle_table.cell([r for r in rows if r["method"] == "planner"])
    assert c["collided_pct"] == 50.0 and c["reached_pct"] == 100.0 and np.isclose(c["distance_cm"], 2.0)
    assert obstacle_table.time_ratio(rows) == 10.0  # median 30 ms / median 3 ms
    g = obstacle_table.goals_check(rows)
    assert g["n"] == 2 and g["collided_pct"] == 50.0
    assert obstacle_table.joint_path_length(np.array([[0, 0, 0, 0, 0], [3, 4, 0, 0, 0], [3, 4, 0, 0, 1.0]])) == 6.0
    t = obstacle_table.table(rows, ["box"], ("planner", "rrtconnect", "oracle", "replay"))
    assert [r[1] for r in t] == ["planner", "rrtconnect", "oracle"] and t[2][4] == "–"  # oracle: no reached


def test_E8_is_registered_with_quick_and_full_sizes():
    quick, full = runner.resolve(["E8"], True)["E8"], runner.resolve(["e8"], False)["E8"]
    assert quick.variable == full.variable == "scene" and quick.conditions == [s.name for s in obstacle_scenes.SCENES]
    assert quick.reaches < 10 and full.reaches >= 200 and full.test >= 1000
    assert any(f.startswith("plan.hand_clearance=") for f in full.fixed)
    assert "E8" not in runner.resolve(["all"], True)  # all: the paper's protocol and E6, as before


def test_the_readme_holds_the_e8_tables_of_the_committed_reports():
    """The current run's table (docs/results/E8/report.json) and the stored run's before the forward
    body (decoder-body/)."""
    import json
    from pathlib import Path
    from reach.services.evaluator.obstacles import readme_table
    root = Path(__file__).resolve().parents[2]
    for run in ("", "decoder-body/"):
        report = json.loads((root / f"docs/results/E8/{run}report.json").read_text())
        table = readme_table(report)
        assert "planner-arm" in table and table in (root / "README.md").read_text(), run


def test_the_readme_e8_prose_cites_the_committed_report():
    """The README's E8 bullets about the current run are hand-written; their figures are checked
    against report.json, and the seeds' counts and sums against palm-seeds/, forward-seeds/ and
    smooth-check-seeds/."""
    import json
    from pathlib import Path
    from reach.services.evaluator import rerun_page
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())  # line breaks folded
    tables = json.loads((root / "docs/results/E8/report.json").read_text())["experiments"]["E8"]["tables"]
    rows = tables[1]["rows"]
    arm = [r for r in rows if r[1] == "planner-arm"]
    missed = [r[0] for r in arm if not rerun_page.met(r)]
    assert missed == ["wall"] and "in four scenes; over the wall it collides in 3.78 %" in readme
    for r in arm:  # the goals table: collided / reached / end distance on the pairs RRTConnect solved
        want = " | ".join(f"{float(v):.3g}" if float(v) else "0" for v in r[5:8])
        assert f"| {r[0]} | {want} |" in readme, (r[0], want)
    hand_met = [r[0] for r in rows if r[1] == "planner" and rerun_page.met(r)]
    assert hand_met == ["box", "shelf"] and "around the box and on the shelf only" in readme
    span = {p: "{:.2f}-{:.2f}".format(min(v), max(v)) for p in ("planner-arm", "planner")
            for v in [[float(r[3]) for r in rows if r[1] == p]]}
    assert (f"RRTConnect's whole pipeline over planner-arm is {span['planner-arm']} at the median in this run, and "
            f"over planner {span['planner']}.") in readme, span
    seeds = {run: json.loads((root / f"docs/results/E8/{run}/per_seed.json").read_text())["seeds"]
             for run in ("palm-seeds", "forward-seeds", "smooth-check-seeds")}
    arm_rows = {run: [[r for r in rows if r[1] == "planner-arm"] for _, rows in sorted(ps.items())]
                for run, ps in seeds.items()}
    counts = {run: " / ".join(str(sum(rerun_page.met(r) for r in rs)) for rs in per) for run, per in arm_rows.items()}
    assert f"planner-arm meets them in {counts['palm-seeds']} scenes" in readme, counts
    assert f"forward-seeds/): {counts['forward-seeds']} scenes" in readme, counts
    assert f"[docs/measurements/reruns.md](docs/measurements/reruns.md)): {counts['smooth-check-seeds']} scenes" in readme
    total = {run: f"{sum(float(r[5]) for rs in per for r in rs):.2f}" for run, per in arm_rows.items()}
    assert (f"{total['smooth-check-seeds']} with the decoder's body, {total['forward-seeds']} with the forward body, "
            f"{total['palm-seeds']} with two palm layers") in readme, total
    cells = {run: sum(rerun_page.met(r) for rs in per for r in rs) for run, per in arm_rows.items()}
    assert f"meet the goals in {cells['palm-seeds']} of the 15 scene-seed cells against {cells['forward-seeds']}" in readme
    main = tables[0]
    cell = {(r[0], r[1]): r for r in main["rows"]}
    blind = [float(cell[(s, m)][main["columns"].index("collided %")]) for s in ("box", "wall", "pillar", "gap")
             for m in ("oracle", "nn", "lwlr")]
    assert f"{min(blind):g}-{max(blind):g} % of the reaches in four of the five scenes" in readme


def test_the_readme_e8_prose_cites_the_stored_decoder_body_report():
    """The README's bullets on the stored run before the forward body, against decoder-body/report.json."""
    import json
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())  # line breaks folded
    tables = json.loads((root / "docs/results/E8/decoder-body/report.json").read_text())["experiments"]["E8"]["tables"]
    cols = tables[0]["columns"]
    cell = {(r[0], r[1]): r for r in tables[0]["rows"]}
    col = lambda s, m, c: float(cell[(s, m)][cols.index(c)])  # noqa: E731
    for s in ("wall", "gap", "box", "pillar"):
        arm, hand = col(s, "planner-arm", "collided %"), col(s, "planner", "collided %")
        assert f"{arm:.1f} against {hand:.1f} %" in readme or f"{arm:.1f} against {hand:.1f}" in readme, s
    assert f"{col('pillar', 'planner-arm', 'reached %'):.1f} against {col('pillar', 'planner', 'reached %'):.1f}" in readme
    ratios = [float(r[3]) for r in tables[1]["rows"]]
    assert f"ratio {min(ratios):.2f}-{max(ratios):.2f}" in readme
    blind = [col(s, m, "collided %") for s in ("box", "wall", "pillar", "gap") for m in ("oracle", "nn", "lwlr")]
    assert f"{min(blind):g}-{max(blind):g} % of the reaches" in readme
    replay = [col(s, "replay", "collided %") for s in ("box", "wall", "pillar", "shelf", "gap")]
    assert f"replay in {min(replay):g}-{max(replay):g} %" in readme


def test_the_readme_e8_paragraph_on_more_babbling_cites_its_reports():
    """The 4800- and 9600-trajectory runs (docs/results/E8/train-*) against the 2400 one before the error ladder:
    every per-scene figure of the README's paragraph, from the pairs rrtconnect solved."""
    import json
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())
    text = readme[readme.index("Twice and four times the babbling"):readme.index("The paper's 2400 stays E8's default")]
    old, b48, b96 = (json.loads((root / f"docs/results/E8/{d}report.json").read_text())
                     for d in ("no-error-ladder/", "train-4800/", "train-9600/"))  # all three without the error ladder
    for rep, n in ((b48, 4800), (b96, 9600)):
        assert f"{n} training trajectories" in rep["meta"]["experiments"]["E8"]["notes"]
    assert f"2026-12-21, {b48['meta']['run']['seconds']:.0f} s and {b96['meta']['run']['seconds']:.0f} s" in text

    def there(rep: dict, method: str, col: str) -> list[float]:
        t = rep["experiments"]["E8"]["tables"][1]
        return [float(r[t["columns"].index(col)]) for r in t["rows"] if r[1] == method]

    def slashes(values, digits: list[int]) -> str:
        return " / ".join(f"{v:.{d}f}" if v else "0" for v, d in zip(values, digits))

    c, r, e = "planner collided % there", "planner reached % there", "planner end dist median there (cm)"
    arm = [2, 2, 1, 2, 2]
    assert f"planner-arm collides in {slashes(there(b48, 'planner-arm', c), arm)} % with 4800 and " \
           f"{slashes(there(b96, 'planner-arm', c), arm)} % with 9600 (with 2400: " \
           f"{slashes(there(old, 'planner-arm', c), arm)} %)" in text
    assert f"With 4800 it reaches {slashes(there(b48, 'planner-arm', r), [1, 1, 1, 0, 1])} %" in text
    assert f"ends {slashes(there(b48, 'planner-arm', e), [2] * 5)} cm" in text
    hand = [1] * 5
    assert f"planner (the hand map) collides in {slashes(there(b48, 'planner', c), hand)} % with 4800 and " \
           f"{' / '.join(f'{v:.1f}' for v in there(b96, 'planner', c))} % with 9600 (with 2400: " \
           f"{slashes(there(old, 'planner', c), hand)} %)" in text
    ok = [a <= 2 and b >= 90 and d <= 1.5 for a, b, d in zip(*(there(b48, "planner-arm", k) for k in (c, r, e)))]
    assert ok == [True, True, False, True, False]  # box, wall, shelf met; pillar, gap not
    spans = []
    for rep in (b48, b96):
        main = rep["experiments"]["E8"]["tables"][0]
        ms = [float(row[main["columns"].index("plan median (ms)")]) for row in main["rows"] if row[1] == "planner-arm"]
        spans.append(f"{min(ms):.1f}-{max(ms):.1f}")
    assert f"planner-arm {spans[0]} ms at the median with 4800 and {spans[1]} ms with 9600" in text
    ratios = [there(rep, "planner-arm", "plan time rrtconnect / planner (median)") for rep in (b48, b96)]
    assert f"pipeline / planner-arm was {min(ratios[0]):.2f}-{max(ratios[0]):.2f} and " \
           f"{min(ratios[1]):.2f}-{max(ratios[1]):.2f} in those runs" in text
    assert f"planned {1 / max(ratios[1]):.1f}-{1 / min(ratios[1]):.0f} times faster than planner-arm" in text
    for scene, i in (("pillar", 2), ("wall", 1)):
        a, b = there(old, "planner-arm", c)[i], there(b48, "planner-arm", c)[i]
        assert f"{a:.{1 if i == 2 else 2}f} -> {b:.{1 if i == 2 else 2}f} %" in text, scene
    met96 = [x <= 2 for x in there(b96, "planner-arm", c)]
    assert met96 == [False, False, False, True, False] and "with 9600 it meets the collision goal on the shelf only" in text
    assert f"reached only {there(b96, 'planner', r)[3]:.0f} % on the shelf" in text
    gap = [there(rep, "planner", c)[-1] for rep in (b48, b96)]
    assert f"hand map improved through the gap ({gap[0]:.1f} -> {gap[1]:.1f} %)" in text
    solved = there(b48, "planner-arm", "rrtconnect solved")
    assert solved == there(b96, "planner-arm", "rrtconnect solved")  # the same pairs
    # reaches that touched, rounded: the share is of the reaches executed there, n counts the pairs
    more = [round((a - b) * n / 100) for a, b, n in zip(there(b96, "planner-arm", c), there(b48, "planner-arm", c), solved)]
    assert [(m > 0) - (m < 0) for m in more] == [1, 1, 1, -1, 0] and max(more) <= 6 and more[3] == -1  # box wall pillar shelf gap
    assert "it collided more around the box, over the wall and around the pillar, by a few reaches each, as " \
           "often through the gap and one reach less on the shelf" in text
    limits = readme[readme.index("More babbling was measured before the error ladder only"):]
    limits = limits[:limits.index("with four times it did no better.")]

    def arm_ms(rep: dict) -> list[float]:
        m = rep["experiments"]["E8"]["tables"][0]
        return [float(row[m["columns"].index("plan median (ms)")]) for row in m["rows"] if row[1] == "planner-arm"]

    longer = [b / a for a, b in zip(arm_ms(old), arm_ms(b48))]
    assert f"plans took {min(longer):.1f}-{max(longer):.1f} times as long" in limits
    assert f"collided half as often around the pillar ({there(b48, 'planner-arm', c)[2]:.1f} %)" in limits


def test_the_readme_e8_error_ladder_figures_cite_the_run_and_the_run_before():
    """The README's comparison of E8 with the error ladder (docs/results/E8/decoder-body/) against the run before
    it (no-error-ladder/), and its bullet on the issue's goals, figure by figure."""
    import json
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())
    new, old = (json.loads((root / f"docs/results/E8/{d}report.json").read_text())["experiments"]["E8"]["tables"]
                for d in ("decoder-body/", "no-error-ladder/"))

    def main(tables, scene, method, col):
        t = tables[0]
        return next(r for r in t["rows"] if r[:2] == [scene, method])[t["columns"].index(col)]

    def there(tables, scene, method, col):
        t = tables[1]
        return float(next(r for r in t["rows"] if r[:2] == [scene, method])[t["columns"].index(col)])

    scenes = ("box", "wall", "pillar", "shelf", "gap")
    g3 = lambda v: "0" if v == 0 else "100" if v == 100 else f"{v:#.3g}"  # noqa: E731 - as the README writes them
    for m in ("planner", "planner-arm"):  # the error ladder changes no plan's reaching its goal group
        assert [main(new, s, m, "reached %") for s in scenes] == [main(old, s, m, "reached %") for s in scenes]
    for m, ss in (("planner-arm", ("wall", "pillar")), ("planner", ("box", "wall", "pillar", "gap"))):
        for s in ss:
            a, b = main(old, s, m, "collided %"), main(new, s, m, "collided %")
            assert b < a and f"{s} {a:.3g} -> {b:.3g} %" in readme.replace("around the ", "").replace(
                "over the ", "").replace("through the ", ""), (m, s)
    c, r, e = "planner collided % there", "planner reached % there", "planner end dist median there (cm)"

    def met(tables, m):
        return [s for s in scenes if there(tables, s, m, c) <= 2 and there(tables, s, m, r) >= 90
                and there(tables, s, m, e) <= 1.5]

    assert met(new, "planner-arm") == ["box", "wall", "shelf", "gap"] and met(new, "planner") == ["box", "pillar", "shelf"]
    assert met(old, "planner-arm") == ["box", "shelf", "gap"] and met(old, "planner") == ["shelf"]
    for m, s in (("planner-arm", "box"), ("planner-arm", "wall"), ("planner-arm", "shelf"), ("planner-arm", "gap"),
                 ("planner", "box"), ("planner", "pillar"), ("planner", "shelf")):
        want = "{} %, {} %, {} cm".format(*(g3(there(new, s, m, k)) for k in (c, r, e)))
        assert want in readme, (m, s, want)
    assert f"around the pillar it collides in {there(new, 'pillar', 'planner-arm', c):.3g} %" in readme
    q = "plan time rrtconnect / planner (median)"
    gap = [there(t, "gap", "planner", q) for t in (old, new)]
    assert f"fell from {gap[0]:.3f} to {gap[1]:.3f} there" in readme and gap[1] < gap[0]
    moves = {(s, m): there(new, s, m, q) - there(old, s, m, q) for s in scenes for m in ("planner", "planner-arm")
             if s != "gap"}
    up, down = max(moves, key=moves.get), min(moves, key=moves.get)
    assert up == ("box", "planner") and down == ("shelf", "planner") and max(map(abs, moves.values())) <= 0.2 + 5e-4
    assert (f"around the box {there(old, 'box', 'planner', q):.2f} -> {there(new, 'box', 'planner', q):.2f}, on the "
            f"shelf {there(old, 'shelf', 'planner', q):.2f} -> {there(new, 'shelf', 'planner', q):.2f})") in readme
    assert all(f"({there(new, s, 'planner', c):.3g} %)" in readme for s in ("wall", "gap"))


def test_the_readme_performance_paragraph_cites_the_stored_obstacles_benchmark():
    """The ratios the README's performance section gives for the run with the error ladder are the
    stored section obstacles of docs/benchmarks.md (min-max over the five scenes, free space apart)."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())
    text = (root / "docs/benchmarks.md").read_text()
    sec = text[text.index("<!-- bench:obstacles:begin -->"):text.index("<!-- bench:obstacles:end -->")]
    assert "2026-12-21 08:09 UTC" in sec and "2026-12-21 08:09 UTC" in readme
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in sec.splitlines() if line.startswith("| ")]
    head, body = rows[0], rows[1:]
    ratio = {r[0]: [tuple(float(x) for x in r[head.index(c)].split(" / ")) for c in head[-2:]] for r in body}
    scenes = [s for s in ratio if s not in ("free", "scene")]
    span = lambda i, j: f"{min(ratio[s][i][j] for s in scenes):.2f}-{max(ratio[s][i][j] for s in scenes):.2f}"  # noqa: E731
    assert (f"pipeline / planner {span(0, 1)} and pipeline / planner-arm {span(1, 1)} (free space "
            f"{ratio['free'][0][1]:.2f} and {ratio['free'][1][1]:.2f}), solve / planner {span(0, 0)}, solve / "
            f"planner-arm {span(1, 0)}") in readme
    ms = {r[0]: r for r in body}
    assert f"through the gap ({float(ms['gap'][head.index('planner ms')]):.2f} ms" in readme
    first = [float(ms[sc][head.index("planner-arm first plan (masks) ms")]) for sc in scenes]
    assert f"a new scene costs the arm map {min(first):.0f}-{max(first):.0f} ms before its first plan" in readme
    assert (f"free-space plans, which no ladder touches, {float(ms['free'][head.index('planner ms')]):.2f} and "
            f"{float(ms['free'][head.index('planner-arm ms')]):.2f} ms") in readme


def _readme_and_causes(section: str) -> tuple[str, str, dict]:
    """(the README, whitespace folded; docs/benchmarks.md's ``section``; its rows by (planner, scene))."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())
    text = (root / "docs/benchmarks.md").read_text()
    sec = text[text.index(f"<!-- bench:{section}:begin -->"):text.index(f"<!-- bench:{section}:end -->")]
    rows = {tuple(r[:2]): r for r in ([c.strip() for c in line.strip("|").split("|")]
                                      for line in sec.splitlines() if line.startswith("| planner"))}
    return readme, sec, rows


def test_the_readme_cites_the_collision_causes_with_the_error_ladder():
    readme, _, rows = _readme_and_causes("collision_causes_error_ladder")
    arm, hand = rows[("planner-arm", "all five")], rows[("planner", "all five")]
    # plans, collided, neurons, between, smoothing, tracking
    assert f"planner-arm {arm[3]} of {arm[2]} plans" in readme and arm[6] == arm[3] == rows[("planner-arm", "gap")][3]
    assert f"planner {hand[3]} of {hand[2]}, {hand[4]} of them at a path neuron" in readme
    assert rows[("planner-arm", "pillar")][3] == rows[("planner", "pillar")][3] == "0"


def test_the_readme_cites_the_4800_run_with_the_error_ladder():
    import json
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    readme = " ".join((root / "README.md").read_text().split())
    text = readme[readme.index("Twice the babbling with the error ladder"):]
    text = text[:text.index("with 2400).")]
    new, old, cur = (json.loads((root / f"docs/results/E8/{d}report.json").read_text())
                     for d in ("train-4800-error-ladder/", "train-4800/", "decoder-body/"))
    assert "4800 training trajectories" in new["meta"]["experiments"]["E8"]["notes"]
    assert "plan.error_ladder=[0.35]" in new["meta"]["experiments"]["E8"]["notes"]
    assert f"{new['meta']['run']['seconds']:.0f} s" in text

    def there(rep, method, col):
        t = rep["experiments"]["E8"]["tables"][1]
        return [float(r[t["columns"].index(col)]) for r in t["rows"] if r[1] == method]

    c, r, e = "planner collided % there", "planner reached % there", "planner end dist median there (cm)"
    def slashes(values, digits: list[int]) -> str:
        return " / ".join(f"{v:.{d}f}" if v else "0" for v, d in zip(values, digits))

    assert f"planner-arm collides in {slashes(there(new, 'planner-arm', c), [2] * 5)} %" in text
    assert f"(without the error ladder {slashes(there(old, 'planner-arm', c), [2, 2, 1, 2, 2])} %)" in text
    assert f"reaches {slashes(there(new, 'planner-arm', r), [1, 1, 1, 0, 1])} %" in text
    assert f"ends {slashes(there(new, 'planner-arm', e), [2] * 5)} cm" in text
    assert f"planner collides in {slashes(there(new, 'planner', c), [1] * 5)} %" in text
    assert f"(without: {slashes(there(old, 'planner', c), [1] * 5)} %)" in text
    ok = lambda rep, m: [a <= 2 and b >= 90 and d <= 1.5 for a, b, d in zip(*(there(rep, m, k) for k in (c, r, e)))]  # noqa: E731
    assert ok(new, "planner-arm") == ok(cur, "planner-arm") == [True, True, False, True, True]
    assert f"({there(new, 'planner-arm', c)[2]:.2f} against {there(cur, 'planner-arm', c)[2]:.2f} %)" in text
    assert f"as with 2400 ({there(cur, 'planner', c)[2]:.2f} %)" in text
    main = new["experiments"]["E8"]["tables"][0]
    ms = [float(x[main["columns"].index("plan median (ms)")]) for x in main["rows"] if x[1] == "planner-arm"]
    assert f"planner-arm plans take {min(ms):.1f}-{max(ms):.1f} ms" in text
    m0 = cur["experiments"]["E8"]["tables"][0]
    ms0 = [float(x[m0["columns"].index("plan median (ms)")]) for x in m0["rows"] if x[1] == "planner-arm"]
    assert text.endswith(f"({min(ms0):.1f}-{max(ms0):.1f} ")
    moved = [round((b - a) * n / 100) for a, b, n in zip(there(cur, "planner-arm", c), there(new, "planner-arm", c),
                                                       there(new, "planner-arm", "rrtconnect solved"))]
    assert moved[0] == 1 and moved[1] < 0 and moved[4] < 0 and max(map(abs, moved)) <= 2  # box, wall, gap


def test_the_readme_cites_the_collisions_on_the_validation_pairs_no_choice_was_made_on():
    import re
    readme, sec, rows = _readme_and_causes("collision_causes_error_ladder_more")
    assert "--pairs 400 --skip 60 --label error_ladder_more" in sec

    def plain(method, scenes):
        """(collided, plans) at the plain ladder's rungs (no 'x error') over these scenes."""
        hit = n = 0
        for s in scenes:
            for rung, a, b in re.findall(r"([0-9.]+ m(?: \+ [0-9.]+ x error)?): (\d+) / (\d+)", rows[(method, s)][8]):
                if "error" not in rung:
                    hit, n = hit + int(a), n + int(b)
        return hit, n

    scenes = ("box", "wall", "pillar", "shelf", "gap")
    arm, hand = rows[("planner-arm", "all five")], rows[("planner", "all five")]
    assert f"planner-arm touches in {arm[3]} of {arm[2]} plans, {rows[('planner-arm', 'pillar')][3]} of " \
           f"{rows[('planner-arm', 'pillar')][2]} around the pillar" in readme
    hit, n = plain("planner-arm", scenes)
    assert f"{hit} of its {arm[3]} come from the plain ladder" in readme and f"({hit} of its {n} such plans)" in readme
    gap = rows[("planner", "gap")]
    last = re.findall(r"([0-9.]+) m: (\d+) / (\d+)", gap[8])[-1]  # the plain ladder's last rung
    assert float(last[0]) == 0.03 and last[1] == last[2] == gap[3]
    assert f"planner in {hand[3]} of {hand[2]}, through the gap {gap[3]} of {gap[2]}" in readme
    assert f"a plain plan at its last rung ({last[1]} of {last[2]})" in readme
