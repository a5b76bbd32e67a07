"""The environment variables reach reads, in one frozen dataclass.

Read them with ``Env.from_environ()`` where they are needed (not at import: tests and
``reach up`` change the environment between calls). An empty variable counts as unset.

    REACH_HOME               the run folder (data, models, logs, supervisord sockets); overrides
                             the configuration's paths.home
    REACH_RERUN_DIR          recorders write <dir>/<name>.rrd (services/common/viz.py)
    REACH_RERUN_PROXY        the live rerun proxy URL recorders tee to; when set, ``reach up``
                             starts no proxy of its own (the services inherit this one)
    REACH_RERUN_PORT         the port of the proxy ``reach up`` supervises (default 9876)
    REACH_RERUN_PLAN_FRAMES  beta frames logged per plan (0: none; default 40)
    REACH_RERUN_PLAN_POINTS  neurons per beta frame, at most (default 20000)
    REACH_RERUN_PLAN_BUDGET  beta points per plan, all frames together, at most (default 200000)
    RERUN=off                no recorder and no proxy anywhere (any case: off, OFF)
    RERUN_CLI_PATH           the rerun executable to use (default: the one in the rerun-sdk wheel)
"""

from __future__ import annotations

import os
import typing
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import ClassVar

from reach.shared.errors import BadRequest


@dataclass(frozen=True, kw_only=True)
class Env:
    """One field per variable (see the module docstring); None where the variable is unset."""

    home: str | None = None
    rerun_dir: str | None = None
    rerun_proxy: str | None = None
    rerun_port: int | None = None
    rerun_plan_frames: int | None = None
    rerun_plan_points: int | None = None
    rerun_plan_budget: int | None = None
    rerun_off: bool = False
    rerun_cli_path: str | None = None

    # field -> the variable it is read from
    NAMES: ClassVar[dict[str, str]] = {
        "home": "REACH_HOME", "rerun_dir": "REACH_RERUN_DIR", "rerun_proxy": "REACH_RERUN_PROXY",
        "rerun_port": "REACH_RERUN_PORT", "rerun_plan_frames": "REACH_RERUN_PLAN_FRAMES",
        "rerun_plan_points": "REACH_RERUN_PLAN_POINTS", "rerun_plan_budget": "REACH_RERUN_PLAN_BUDGET",
        "rerun_off": "RERUN", "rerun_cli_path": "RERUN_CLI_PATH"}

    @classmethod
    def from_environ(cls, environ: Mapping[str, str] | None = None) -> Env:
        """Read the variables from ``environ`` (default: ``os.environ``, as it is now).

        Raises BadRequest naming the variable when an integer one is not an integer."""
        environ = os.environ if environ is None else environ
        values: dict[str, object] = {}
        hints = typing.get_type_hints(cls)
        for f in fields(cls):
            raw = environ.get(cls.NAMES[f.name]) or None
            if f.name == "rerun_off":
                values[f.name] = (raw or "").lower() == "off"
            elif raw is not None and hints[f.name] == int | None:
                try:
                    values[f.name] = int(raw)
                except ValueError:
                    raise BadRequest(f"{cls.NAMES[f.name]}: expected an integer, got {raw!r}",
                                     field=cls.NAMES[f.name]) from None
            else:
                values[f.name] = raw
        return cls(**values)
