"""docs/measurements/reruns.md (E8 on another machine and across babbling seeds) is generated from
its records, and what it and the README say of them holds."""

from __future__ import annotations

import json

from reach.services.evaluator import rerun_page


def test_the_reruns_page_is_generated_from_its_records() -> None:
    assert (rerun_page.DOCS / "reruns.md").read_text() == rerun_page.page()


def test_the_obstacle_blind_methods_repeat_and_one_machine_repeats_itself() -> None:
    def tables(folder: str) -> list:
        return json.loads((rerun_page.RESULTS / folder / "report.json").read_text())["experiments"]["E8"]["tables"]

    stored, here = tables(""), tables("rerun-here")
    cols = stored[0]["columns"]
    blind = lambda t: [r for r in t[0]["rows"] if r[1] in ("oracle", "replay", "nn", "lwlr")]  # noqa: E731
    assert blind(stored) == blind(here) and len(blind(here)) == 20  # the same episodes, the same goals
    learned = lambda t: [r[:cols.index("plan median (ms)")] for r in t[0]["rows"] if r[1].startswith("planner")]  # noqa: E731
    assert learned(stored) != learned(here)  # other models
    seeds = json.loads((rerun_page.RESULTS / "seeds" / "per_seed.json").read_text())["seeds"]
    drop_time = lambda rows: sorted(r[:3] + r[4:] for r in rows)  # noqa: E731 - the ratio of plan times left out
    here_rows = rerun_page.ratio_rows({"experiments": {"E8": {"tables": here}}})
    assert drop_time(seeds["1"]) == drop_time(here_rows)  # seed 1 learned again in another run: the same
    old = tables("rerun-here/at-4199be5")  # the stored run's own commit, here
    assert learned(old) == learned(here) and blind(old) == blind(here)
    assert drop_time(rerun_page.ratio_rows({"experiments": {"E8": {"tables": old}}})) == drop_time(here_rows)
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    assert "Two runs here at two commits, the stored run's own (4199be5) and 5e10118, gave the same tables but " \
           "for plan times" in readme


def test_the_readme_cites_the_reruns() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    runs = {label: rows for label, _, rows in rerun_page.load_runs()}

    def n_met(label: str, planner: str) -> int:
        return sum(rerun_page.met(runs[label][(s, planner)]) for s in rerun_page.SCENES)

    seeds = [n_met(f"seeds, seed {k}", "planner-arm") for k in (1, 2, 3)]
    hand = [n_met(f"seeds, seed {k}", "planner") for k in (1, 2, 3)]
    assert (f"planner-arm meets the issue's collision, reach and accuracy goals in {n_met('stored, seed 1', 'planner-arm')} "
            f"scenes in the stored run and in {n_met('here, seed 1', 'planner-arm')} here") in readme
    assert f"babbling seeds 1, 2 and 3 here: {' / '.join(map(str, seeds))} scenes (planner: " \
           f"{' / '.join(map(str, hand))})" in readme
    assert f"planner: {n_met('stored, seed 1', 'planner')} stored, {n_met('here, seed 1', 'planner')} here" in readme
    sc = [n_met(f"smooth_check seeds, seed {k}", "planner-arm") for k in (1, 2, 3)]
    sch = [n_met(f"smooth_check seeds, seed {k}", "planner") for k in (1, 2, 3)]
    assert f"planner-arm meets them in {' / '.join(map(str, sc))} scenes across the three seeds (planner: " \
           f"{' / '.join(map(str, sch))})" in readme

    def summed(label: str, planner: str) -> str:
        return f"{sum(float(runs[label][(s, planner)][5]) for s in rerun_page.SCENES):.1f}"

    arm = [f"{summed(f'seeds, seed {k}', 'planner-arm')} -> {summed(f'smooth_check seeds, seed {k}', 'planner-arm')}"
           for k in (1, 2, 3)]
    hand = [f"{summed(f'seeds, seed {k}', 'planner')} -> {summed(f'smooth_check seeds, seed {k}', 'planner')}"
            for k in (1, 2, 3)]
    assert f"collided % summed: {', '.join(arm)})" in readme
    assert f"on seed 1 only ({hand[0]}; seeds 2 and 3: {hand[1]}, {hand[2]})" in readme


def test_box_and_shelf_are_the_scenes_met_in_every_run() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    runs = [rows for _, _, rows in rerun_page.load_runs()]
    every = [s for s in rerun_page.SCENES if all(rerun_page.met(rows[(s, "planner-arm")]) for rows in runs)]
    assert every == ["box", "shelf"] and "Box and shelf hold in every run of planner-arm" in readme
    assert "only around the box and on the shelf in every run" in readme


def test_the_readme_cites_the_narrowed_smoothing_s_measurement_and_its_e8_run() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    text = (rerun_page.ROOT / "docs" / "benchmarks.md").read_text()
    sec = text[text.index("<!-- bench:obstacle_smoothing_error_ladder:begin -->"):
               text.index("<!-- bench:obstacle_smoothing_error_ladder:end -->")]
    rows = {tuple(c.strip() for c in line.strip("|").split("|"))[:2]: [c.strip() for c in line.strip("|").split("|")]
            for line in sec.splitlines() if line.startswith("| planner")}
    figures = lambda cell: [int(x.split(" ")[0]) for x in cell.split(" / ")]  # noqa: E731 - "43 (2.6 %) / 1458 (88.5 %)"
    for planner, want in (("planner-arm", "collides in {n2} of {plans} planner-arm plans against {n0} smoothed and "
                                          "succeeds in {s2} against {s0}"),
                          ("planner", "planner {n2} against {n0} of {plans}, {s2} against {s0} successes")):
        r = rows[(planner, "all five")]
        (n0, s0), (n2, s2) = figures(r[4]), figures(r[7])
        assert want.format(n0=n0, s0=s0, n2=n2, s2=s2, plans=r[2]) in readme, planner
    runs = {label: rows for label, _, rows in rerun_page.load_runs()}
    here, sc = runs["here, seed 1"], runs["smooth_check, seed 1"]
    c = lambda rows, s: float(rows[(s, "planner-arm")][5])  # noqa: E731
    assert f"over the wall fell from {c(here, 'wall'):.2f} to {c(sc, 'wall'):.2f} % and through the gap from " \
           f"{c(here, 'gap'):.2f} to {c(sc, 'gap'):.2f} %" in readme
    assert all(c(here, s) == c(sc, s) for s in ("box", "pillar", "shelf"))
    by_scene = lambda planner, col: {r[1]: figures(r[col])[0] for (m, _), r in rows.items()  # noqa: E731
                                     if m == planner and r[1] not in ("all five", "scene")}
    checked, narrowed = by_scene("planner-arm", 6), by_scene("planner-arm", 7)
    fewer = {s: checked[s] - narrowed[s] for s in checked if checked[s] != narrowed[s]}
    assert fewer == {"gap": 3} and by_scene("planner", 6) == by_scene("planner", 7)
    assert (f'gives {figures(rows[("planner-arm", "all five")][6])[0]} and {figures(rows[("planner", "all five")][6])[0]}; '
            "the narrowing takes 3 more of planner-arm's collisions, all through the gap") in readme
    jerks = rows[("planner-arm", "all five")][8].split(" / ")  # smoothed / unsmoothed / checked / narrowed
    assert jerks[2] == jerks[3] and f"at the same norm jerk (median {jerks[3]} against {jerks[0]} smoothed)" in readme

    def spans(folder: str, planner: str, col: str) -> str:
        rep = json.loads((rerun_page.RESULTS / folder / "report.json").read_text())["experiments"]["E8"]["tables"][0]
        v = [float(r[rep["columns"].index(col)]) for r in rep["rows"] if r[1] == planner]
        return f"{min(v):.{1 if 'jerk' in col else 2}f}-{max(v):.{1 if 'jerk' in col else 2}f}"

    j, q = "phys. jerk median (rad/s³)", "path length q median (rad)"
    assert (f"rose from {spans('rerun-here', 'planner-arm', j)} to {spans('smooth-check', 'planner-arm', j)} rad/s³ "
            f"(planner-arm) and from {spans('rerun-here', 'planner', j)} to {spans('smooth-check', 'planner', j)} "
            f"(planner), their joint path length from {spans('rerun-here', 'planner-arm', q)} to "
            f"{spans('smooth-check', 'planner-arm', q)} rad and from {spans('rerun-here', 'planner', q)} to "
            f"{spans('smooth-check', 'planner', q)}") in readme


def test_the_readme_cites_the_tunes_run_again() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    rec = {m: json.loads((rerun_page.DOCS / f"tune-{m}-rerun.json").read_text()) for m in ("arm", "hand")}
    ladder = lambda r: " -> ".join(f"{c:g}" for c in r["ladder"]["choice"]) + " m"  # noqa: E731
    assert rec["arm"]["error_ladder"]["choice"] == [] and rec["hand"]["error_ladder"]["choice"] == [0.35]
    assert (f"(planner-arm: {ladder(rec['arm'])} and no error ladder; planner: {ladder(rec['hand'])} with the error "
            f"ladder [0.35]);") in readme
    s2, s3 = (json.loads((rerun_page.DOCS / f"tune-arm-rerun-seed{k}.json").read_text()) for k in (2, 3))
    stored = json.loads((rerun_page.DOCS / "tune-arm-error.json").read_text())
    assert ladder(s2) == ladder(s3) == ladder(stored) and s2["setup"]["dataset"].endswith("seed2")
    err = lambda r: ", ".join(f"{k:g}" for k in r["error_ladder"]["choice"])  # noqa: E731
    assert (f"on the models of babbling seeds 2 and 3 (with plan.smooth_check) planner-arm's tune chooses the stored "
            f"ladder, {ladder(s2)}, "
            f"with the error ladders [{err(s2)}] and [{err(s3)}];") in readme
    pa, ph = (json.loads((rerun_page.DOCS / f"tune-{m}-pooled.json").read_text()) for m in ("arm", "hand"))
    assert pa["setup"]["babble_seeds"] == ph["setup"]["babble_seeds"] == [1, 2, 3]
    coll = next(t["collided"] for t in ph["error_ladder"]["trials"] if t["error_ladder"] == ph["error_ladder"]["choice"])
    assert (f"pooled over the three seeds' models (`--seeds 1,2,3`) it chooses {ladder(pa)} with [{err(pa)}] for "
            f"planner-arm and {ladder(ph)} with [{err(ph)}] for planner, whose validation reaches then collide in "
            f"{100 * coll:.1f} %. Until the forward body, E8 kept the stored choices") in readme


def test_the_readme_cites_what_the_path_check_costs() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    text = (rerun_page.ROOT / "docs" / "benchmarks.md").read_text()
    sec = text[text.index("<!-- bench:smooth_check_cost:begin -->"):text.index("<!-- bench:smooth_check_cost:end -->")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in sec.splitlines() if line.startswith("| planner")]
    ratio = [float(r[5]) for r in rows if r[1] != "scene"]
    assert len(ratio) == 10 and all(r[8] == "yes" for r in rows if r[1] != "scene")  # the same neurons
    assert f"costs a plan around obstacles {min(ratio):.2f}-{max(ratio):.2f} times its time without" in readme
    check = [float(r[6]) for r in rows if r[1] != "scene"]
    assert f"takes {min(check):.2f}-{max(check):.2f} ms" in readme
