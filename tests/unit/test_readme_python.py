"""The README's in-process Python (section "From Python") runs as written, on a tiny stored model
in place of var/: the plan block, then the live reach block that continues it."""

from __future__ import annotations

import contextlib
import io
import re

from conftest import REPO


def blocks() -> list[str]:
    text = (REPO / "README.md").read_text()
    part = text.split("## From Python", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", part, re.S)


def test_the_in_process_snippets_run(tiny_models):
    code = [b for b in blocks() if "from reach.client import connect" not in b]
    assert len(code) == 2 and 'store.load_model("var")' in code[0] and "LiveReach" in code[1]
    src = code[0].replace('store.load_model("var")', f'store.load_model({str(tiny_models.parent)!r})')
    ns: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(src, "README plan block", "exec"), ns)
        exec(compile(code[1], "README live block", "exec"), ns)
    lines = out.getvalue().split("\n")
    assert lines[0].split()[0] in ("True", "False")  # p.reached ...
    assert lines[1].split()[0] in ("arrived", "failed", "stopped"), out.getvalue()
