"""The benchmarks' results file, docs/benchmarks.md: one section per benchmark, each between its
markers ``<!-- bench:NAME:begin -->`` / ``<!-- bench:NAME:end -->``. A benchmark replaces its own
section and keeps the others (a new one goes at the end); the file is written atomically (a
temporary file in the same folder, fsync, rename), so a crash leaves the old file or the new one.

    from results import table, write_section
    write_section("sim", table(["what", "figure"], [["execute", "254x real time"]]))

The section header names the machine (``uname -m``, cores) and the date (UTC), and the section
the command line that produced it, unless ``meta`` says otherwise.
"""

from __future__ import annotations

import os
import platform
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from reach.services.common.store import atomic_write

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
INTRO = ("# Benchmarks\n\n"
         "Written by the scripts in benchmarks/ (`make bench` runs the cheap and the service ones): each run "
         "replaces its own section, between its `bench:NAME` markers, and keeps the others. Figures are "
         "wall-clock times on the machine named in the section's header, usually shared with other jobs.\n")
_NAME = re.compile(r"[a-z0-9_]+")


class ResultsFileError(ValueError):
    """The results file has a begin marker without its end marker (or the other way round)."""


def markers(name: str) -> tuple[str, str]:
    """The begin and end marker lines of the section ``name``."""
    if not _NAME.fullmatch(name):
        raise ValueError(f"benchmark name {name!r}: lower-case letters, digits and _ only")
    return f"<!-- bench:{name}:begin -->", f"<!-- bench:{name}:end -->"


def machine() -> dict[str, Any]:
    """This machine and now: {"machine": uname -m, "cores": CPU count, "date": "YYYY-MM-DD HH:MM UTC"}."""
    return dict(machine=platform.machine(), cores=os.cpu_count(),
                date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))


def table(header: Sequence[Any], rows: Sequence[Sequence[Any]]) -> str:
    """A markdown table (a "|" in a cell is escaped)."""
    cell = lambda x: str(x).replace("|", "\\|")  # noqa: E731
    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return "\n".join(lines)


def section(name: str, markdown_table: str, meta: dict[str, Any] | None = None) -> str:
    """The text of one section, markers included.

    meta (all optional): title (default ``name``), machine / cores / date (default this machine,
    now), command (default this process's command line, "" for none), note (a paragraph after the
    table), header (replaces "machine, cores, date" in the header line).
    """
    m = {**machine(), "command": " ".join(["benchmarks/" + Path(sys.argv[0]).name, *sys.argv[1:]]),
         **(meta or {})}
    begin, end = markers(name)
    head = m.get("header") or f"{m['machine']}, {m['cores']} cores, {m['date']}"
    out = [begin, f"## {m.get('title', name)}: {head}", ""]
    if m.get("command"):
        out += [f"`{m['command']}`", ""]
    out.append(markdown_table.strip())
    if m.get("note"):
        out += ["", str(m["note"]).strip()]
    return "\n".join(out + [end])


def replace_section(text: str, name: str, new_section: str) -> str:
    """``text`` with the section ``name`` replaced by ``new_section`` (appended when absent)."""
    begin, end = markers(name)
    i, j = text.find(begin), text.find(end)
    if (i < 0) != (j < 0) or j < i:
        raise ResultsFileError(f"results file: the markers of {name!r} are not a begin/end pair")
    if i < 0:
        return text.rstrip("\n") + "\n\n" + new_section + "\n"
    return text[:i] + new_section + text[j + len(end):]


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename (the
    store's atomic write)."""
    atomic_write(Path(path), text.encode("utf-8"))


def write_section(name: str, markdown_table: str, meta: dict[str, Any] | None = None,
                  path: Path | None = None) -> Path:
    """Replace the section ``name`` of the results file (default docs/benchmarks.md) with this
    table, keep every other section, write atomically; return the file's path."""
    path = Path(path) if path is not None else RESULTS
    text = path.read_text(encoding="utf-8") if path.exists() else INTRO
    atomic_write_text(path, replace_section(text, name, section(name, markdown_table, meta)))
    print(f"results: section {name!r} of {path}")
    return path
