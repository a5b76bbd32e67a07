"""Several babbling seeds in one run (reach experiment --seeds): each seed's extras kept apart."""

from __future__ import annotations

from reach.services.evaluator import experiments as X
from reach.services.evaluator.runner import merge_extra, resolve


def test_several_seeds_keep_each_seed_s_own_tables_and_rows() -> None:
    tables = [dict(caption="Obstacles: per scene", columns=["scene"], rows=[["box"]]),
              dict(caption="Obstacles: the scenes", columns=["scene"], rows=[["box"]])]
    into: dict = {}
    for seed in (1, 2):
        merge_extra(into, {"_tables": tables}, seed)
    assert [t["caption"] for t in into["_tables"]] == [
        "Obstacles: per scene (babbling seed 1)", "Obstacles: the scenes (babbling seed 1)",
        "Obstacles: per scene (babbling seed 2)", "Obstacles: the scenes (babbling seed 2)"]
    assert tables[0]["caption"] == "Obstacles: per scene"  # the experiment's own tables are left as they were
    one: dict = {}
    merge_extra(one, {"_tables": tables}, None)
    assert one["_tables"] == tables
    rows: dict = {}
    merge_extra(rows, {"lnr": {"rmse": 0.1}}, 2)
    merge_extra(rows, {"lnr": {"rmse": 0.2}}, 3)
    assert rows == {"lnr (seed 2)": {"rmse": 0.1}, "lnr (seed 3)": {"rmse": 0.2}}
    # the report's meta takes the experiment's own tables, every seed's (the run of 2026-12-21 with
    # --seeds 1,2,3 stopped here: the renamed "_tables (seed 1)" was read as a condition's row)
    exps = resolve(["E8"], True)
    meta = X.meta_for(exps, {"E8": into}, {})
    assert meta["experiments"]["E8"]["tables"] == into["_tables"]
