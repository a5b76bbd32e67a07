"""benchmarks/results.py: a benchmark replaces its own section of the results file, keeps the
others, and writes atomically."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import results  # noqa: E402

META = dict(machine="x86_64", cores=2, date="2026-12-16 10:00 UTC", command="benchmarks/bench_x.py")


def test_write_replace_keep_others(tmp_path):
    p = tmp_path / "docs" / "benchmarks.md"
    results.write_section("sim", results.table(["what", "figure"], [["execute", "254x"]]), META, p)
    results.write_section("plan", results.table(["N", "ms"], [["1e5", "3.5"]]), dict(META, note="best of 3"), p)
    text = p.read_text()
    assert text.startswith(results.INTRO)
    assert text.index("<!-- bench:sim:begin -->") < text.index("<!-- bench:plan:begin -->")
    assert "## sim: x86_64, 2 cores, 2026-12-16 10:00 UTC" in text and "`benchmarks/bench_x.py`" in text
    assert "| execute | 254x |" in text and "best of 3" in text
    plan_before = text[text.index("<!-- bench:plan:begin -->"):text.index("<!-- bench:plan:end -->")]

    results.write_section("sim", results.table(["what", "figure"], [["execute", "300x"], ["a|b", "1"]]),
                          dict(META, date="2026-12-17 09:00 UTC"), p)
    new = p.read_text()
    assert "254x" not in new and "| execute | 300x |" in new and "| a\\|b | 1 |" in new
    assert "2026-12-17 09:00 UTC" in new and new.count("<!-- bench:sim:begin -->") == 1
    assert new[new.index("<!-- bench:plan:begin -->"):new.index("<!-- bench:plan:end -->")] == plan_before
    assert new.index("<!-- bench:sim:begin -->") < new.index("<!-- bench:plan:begin -->")  # stays in place
    # text outside the sections (an edited intro) is kept too
    p.write_text(new.replace("# Benchmarks", "# Benchmarks (edited)"))
    results.write_section("plan", "| N |\n|---|\n| 1e6 |", dict(META, header="recorded earlier"), p)
    last = p.read_text()
    assert last.startswith("# Benchmarks (edited)") and "## plan: recorded earlier" in last
    assert "| 1e6 |" in last and "1e5" not in last and "| execute | 300x |" in last


def test_atomic_write_leaves_the_old_file_on_failure(tmp_path, monkeypatch):
    p = tmp_path / "benchmarks.md"
    results.write_section("sim", "| a |\n|---|\n| 1 |", META, p)
    before = p.read_text()

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        results.write_section("sim", "| a |\n|---|\n| 2 |", META, p)
    assert p.read_text() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == ["benchmarks.md"]  # no temporary file left


def test_bad_markers_and_names(tmp_path):
    p = tmp_path / "benchmarks.md"
    p.write_text("# B\n\n<!-- bench:sim:begin -->\nhalf a section\n")
    with pytest.raises(results.ResultsFileError):
        results.write_section("sim", "| a |", META, p)
    assert p.read_text() == "# B\n\n<!-- bench:sim:begin -->\nhalf a section\n"
    with pytest.raises(ValueError):
        results.markers("Sim Service")
