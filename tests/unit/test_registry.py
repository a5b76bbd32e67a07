"""The service registry: supervisord programs, the --only names, the keys table in README.md."""

import re


from conftest import REPO
from reach.services import registry
from reach.shared.wire import keys

BEGIN, END = "<!-- keys:begin -->", "<!-- keys:end -->"


def test_programs_sims_first_then_the_services():
    progs = registry.programs(2)
    assert [p.name for p in progs] == ["sim-0", "sim-1", "babbler", "learner", "planner", "reacher",
                                      "evaluator"]
    assert progs[1].args == ("--id", "1") and progs[1].module == "reach.services.sim"
    assert all(p.priority == 20 for p in progs[:2]) and all(p.priority == 30 for p in progs[2:])
    assert [p.name for p in registry.programs(1, ("planner",))] == ["sim-0", "planner"]
    assert [p.name for p in registry.programs(3, ("none",))] == ["sim-0", "sim-1", "sim-2"]
    assert registry.supervised() == ("babbler", "learner", "planner", "reacher", "evaluator")


def test_keys_table_lists_every_declared_key():
    table = registry.keys_table()
    for key in (keys.PLANNER_PLAN, keys.PLANNER_STATUS, keys.LEARNER_TRAIN, keys.LEARNER_ANNOUNCE,
                keys.BABBLER_RUN, keys.BABBLER_EPISODE, keys.EVALUATOR_RUN, keys.sim("<id>", "execute")):
        assert f"| `{key}` |" in table, key
    rows = table.strip().splitlines()[2:]
    assert all(len(re.split(r"(?<!\\)\|", r)) == 6 for r in rows), "a | inside a cell must be escaped"


def test_readme_holds_the_rendered_keys_table():
    text = (REPO / "README.md").read_text()
    assert BEGIN in text and END in text, f"README.md lost its {BEGIN} ... {END} markers"
    inside = text.split(BEGIN, 1)[1].split(END, 1)[0]
    assert inside.strip() == registry.keys_table().strip(), \
        "README's keys table is stale: replace it with reach.services.registry.keys_table()"
