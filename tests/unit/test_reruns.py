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
    drop_time = lambda rows: sorted(r[:3] + r[4:] for r in rows)  # noqa: E731
    assert drop_time(seeds["1"]) == drop_time(here[1]["rows"])  # seed 1 learned again in another run: the same


def test_the_readme_cites_the_reruns() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    runs = {label: rows for label, _, rows in rerun_page.load_runs()}

    def n_met(label: str, planner: str) -> int:
        return sum(rerun_page.met(runs[label][(s, planner)]) for s in rerun_page.SCENES)

    seeds = [n_met(f"seeds, seed {k}", "planner-arm") for k in (1, 2, 3)]
    hand = [n_met(f"seeds, seed {k}", "planner") for k in (1, 2, 3)]
    assert (f"planner-arm meets the issue's goals in {n_met('stored, seed 1', 'planner-arm')} scenes in the stored "
            f"run and in {n_met('here, seed 1', 'planner-arm')} here") in readme
    assert f"babbling seeds 1, 2 and 3 here: {' / '.join(map(str, seeds))} scenes (planner: " \
           f"{' / '.join(map(str, hand))})" in readme
    assert f"planner: {n_met('stored, seed 1', 'planner')} stored, {n_met('here, seed 1', 'planner')} here" in readme
    assert f"with plan.smooth_check {n_met('smooth_check, seed 1', 'planner-arm')} scenes" in readme


def test_box_and_shelf_are_the_scenes_met_in_every_run() -> None:
    readme = " ".join((rerun_page.ROOT / "README.md").read_text().split())
    runs = [rows for _, _, rows in rerun_page.load_runs()]
    every = [s for s in rerun_page.SCENES if all(rerun_page.met(rows[(s, "planner-arm")]) for rows in runs)]
    assert every == ["box", "shelf"] and "Box and shelf hold in every run" in readme
    assert "only around the box and on the shelf in every run" in readme
