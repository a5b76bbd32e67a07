"""The README's performance figures of 2026-12-21 afternoon are the stored sections of
docs/benchmarks.md: plan_core (the performance table), prefetch, plan_concurrency, obstacles_here, obstacles_forward, obstacles_palm
(the side-by-side run) and wakeup (the Zenoh limit)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _readme() -> str:
    return " ".join((ROOT / "README.md").read_text().split())


def _section(name: str) -> tuple[str, list[str], dict[str, list[str]]]:
    """(the section's text, its first table's header, that table's rows by their first cell)."""
    text = (ROOT / "docs/benchmarks.md").read_text()
    sec = text[text.index(f"<!-- bench:{name}:begin -->"):text.index(f"<!-- bench:{name}:end -->")]
    lines = sec.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    table = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        if not line.startswith("|---"):
            table.append([c.strip() for c in line.strip("|").split("|")])
    return sec, table[0], {r[0]: r for r in table[1:]}


def test_the_performance_table_is_the_stored_plan_core_run() -> None:
    readme = _readme()
    sec, head, rows = _section("plan_core")
    assert "2026-12-21 15:17 UTC" in sec and "2026-12-21 15:12-15:17 UTC" in readme
    m = rows["model 60f1ba"]
    col = lambda r, c: r[head.index(c)]  # noqa: E731
    assert f"| {col(m, 'whole med')} ms median, {float(col(m, 'whole p99')):.2f} ms p99 |" in readme
    assert f"| {col(m, 'core med')} ms median (each plan once " in readme and f"{col(m, 'core p99')} ms p99" in readme
    assert f"{float(col(m, 'floor med')):.2f} ms median, core / it {col(m, 'ratio')}" in readme
    assert f"| {col(m, 'weighted med')} ms median, {col(m, 'weighted p99')} ms p99" in readme
    assert f"| {col(m, 'faithful med')} ms median (20 goals) |" in readme
    s5, s6, s7 = rows["synth 1e+05"], rows["synth 1e+06"], rows["synth 1e+07"]
    assert (f"1e5: {col(s5, 'core med')} / {col(s5, 'core p99')} ms; 1e6: {col(s6, 'core med')} / {col(s6, 'core p99')}"
            f" ms; 8.6e6: {float(col(s7, 'core med')):.2f} / {float(col(s7, 'core p99')):.1f} ms") in readme
    assert (f"model {col(m, 'graph+scratch MiB')} MiB / {col(m, 'RSS GiB')} GiB; 8.6e6 map "
            f"{col(s7, 'graph+scratch MiB')} MiB / {col(s7, 'RSS GiB')} GiB") in readme
    four = [line for line in sec.splitlines() if line.startswith("| model 60f1ba |") and line.count("|") == 5]
    threads, cores = (c.strip() for c in four[0].strip("|").split("|")[1:3])  # the 4 threads / 1 table
    assert f"{threads}x throughput on the model (the process got {cores} cores)" in readme


def test_the_prefetch_row_is_the_stored_prefetch_run() -> None:
    readme = _readme()
    sec, head, rows = _section("prefetch")
    assert "2026-12-21 15:25 UTC" in sec and "section `prefetch`, 15:25 UTC" in readme
    ratio = {k: r[head.index("with / without, per plan (median)")] for k, r in rows.items()}
    model = next(k for k in rows if k.endswith("whole plan") and "weighted" not in k)
    assert (f"default mode: synthetic 1e6 core {ratio['synth 1e+06, core']}; 8.6e6 core {ratio['synth 1e+07, core']}"
            in readme)
    assert f"E8's hand model, whole plan, {ratio[model]}" in readme
    weighted = next(k for k in rows if k.endswith("weighted whole plan"))
    assert (f"Weighted mode: 1e6 core {ratio['synth 1e+06, weighted core']}, 8.6e6 core "
            f"{ratio['synth 1e+07, weighted core']}, the model's whole plan {ratio[weighted]}") in readme
    assert all(r[-1] == "yes" for r in rows.values())  # the same plans both ways


def test_the_concurrency_row_is_the_stored_plan_concurrency_run() -> None:
    readme = _readme()
    sec, head, rows = _section("plan_concurrency")
    assert "2026-12-21 15:21 UTC" in sec
    inp, svc = rows["in process (threads)"], rows["over the services"]
    pooled = head.index("4 clients / 1, all rounds pooled")
    rng = lambda r: r[head.index("per round: median (range)")].split("(")[1].rstrip(")")  # noqa: E731
    assert (f"in process {inp[pooled]}x pooled (per round {rng(inp)}), over the services {svc[pooled]}x pooled "
            f"({rng(svc)})") in readme
    assert inp[-1] == svc[-1] == "yes"


def test_the_side_by_side_sentence_is_the_stored_obstacles_here_run() -> None:
    readme = _readme()
    sec, head, rows = _section("obstacles_here")
    assert "2026-12-21 15:26 UTC" in sec
    ratio = {s: [tuple(float(x) for x in r[head.index(c)].split(" / ")) for c in head[-2:]] for s, r in rows.items()}
    scenes = [s for s in ratio if s != "free"]
    span = lambda i, j: f"{min(ratio[s][i][j] for s in scenes):.2f}-{max(ratio[s][i][j] for s in scenes):.2f}"  # noqa: E731
    pipeline = [float(r[head.index("pipeline ms")]) for r in rows.values()]
    assert (f"with the three-stage one (15:26 UTC, the stored section) pipeline / planner {span(0, 1)} and pipeline / "
            f"planner-arm {span(1, 1)} (free space {ratio['free'][0][1]:.2f} and {ratio['free'][1][1]:.2f}), solve / "
            f"planner {span(0, 0)} and solve / planner-arm {span(1, 0)}, the pipeline {min(pipeline):.2f}-"
            f"{max(pipeline):.2f} ms") in readme


def test_the_e8_side_by_side_sentence_is_the_stored_runs() -> None:
    """E8's sentence: pipeline / planner-arm (and solve / planner-arm) over the five scenes in
    obstacles_palm, obstacles_forward and obstacles_here, and the speeds it gives for them."""
    readme = _readme()
    spans, solve, secs = {}, {}, {}
    for name in ("obstacles_palm", "obstacles_forward", "obstacles_here"):
        sec, head, rows = _section(name)
        secs[name] = (head, rows)
        pairs = [tuple(float(x) for x in row[len(head) - 1].split(" / ")) for s, row in rows.items() if s != "free"]
        spans[name] = f"{min(p[1] for p in pairs):.2f}-{max(p[1] for p in pairs):.2f}"
        solve[name] = f"{min(p[0] for p in pairs):.2f}-{max(p[0] for p in pairs):.2f}"
    assert "2026-12-21 17:48 UTC" in _section("obstacles_palm")[0]
    assert (f"pipeline / planner-arm is {spans['obstacles_palm']} over the five scenes, and RRTConnect's solve alone "
            f"over planner-arm {solve['obstacles_palm']}. With one palm layer and its ladder (section obstacles_forward, "
            f"16:57 UTC) it was {spans['obstacles_forward']}") in readme
    assert (f"With the decoder's body and its ladder (section obstacles_here, 15:26 UTC) it was "
            f"{spans['obstacles_here']}") in readme
    at = {n: (rows["pillar"][head.index("planner ms")], rows["pillar"][head.index("pipeline ms")])
          for n, (head, rows) in secs.items()}
    assert (f"the unchanged planner's pillar plans {at['obstacles_forward'][0]} and {at['obstacles_palm'][0]} ms, the "
            f"pipeline's {at['obstacles_forward'][1]} and {at['obstacles_palm'][1]} ms") in readme
    assert f"slower ({at['obstacles_here'][0]} and {at['obstacles_here'][1]} ms)" in readme


def test_the_zenoh_wakeups_the_readme_gives_hold_the_stored_run() -> None:
    readme = _readme()
    sec, head, rows = _section("wakeup")
    z = rows["zenoh"]
    at = lambda gap: float(z[head.index(f"after {gap} ms idle")].split()[0])  # noqa: E731
    quoted = {1: (0.357, 0.740), 5: (0.445, 1.288), 0: (0.308, 0.493)}
    assert ("a bare Zenoh query took 0.357-0.740 ms after the caller idled 1 ms (as a client does while its plan "
            "runs) and 0.445-1.288 ms after 5 ms, against 0.308-0.493 ms back to back, in three runs") in readme
    for gap, (lo, hi) in quoted.items():
        assert lo <= at(gap) <= hi  # the stored run is one of the three
