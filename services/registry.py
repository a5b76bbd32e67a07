"""Every service of reach, in one place: name -> module, declaring class, supervisord settings.

It drives ``reach up`` (the supervisord programs, the names ``--only`` takes) and the key
documentation (:func:`keys_table`). The router is special: it is no Service (it routes, it
serves nothing) and deploy/supervisord.conf always starts it first.

Entries name their class as a string so that ``reach up`` never imports a service (MuJoCo,
torch, matplotlib); :meth:`Entry.load` imports it when the declarations are needed.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from reach.shared.wire import codec

if TYPE_CHECKING:
    from reach.services.common.service import Service

SIM_PROGRAM_PRIORITY = 20  # supervisord starts the sims before the services that call them ...
SERVICE_PROGRAM_PRIORITY = 30  # ... and both after the router (10, in deploy/supervisord.conf)


@dataclass(frozen=True, kw_only=True)
class Entry:
    """One service: ``python -m <module>`` runs ``<module>.service:<cls>``.

    per_sim: one program per sim id (``sim-<id>``, ``--id <id>``) instead of one program.
    """

    name: str
    module: str
    cls: str
    per_sim: bool = False

    @property
    def priority(self) -> int:
        return SIM_PROGRAM_PRIORITY if self.per_sim else SERVICE_PROGRAM_PRIORITY

    def load(self) -> "type[Service]":
        return getattr(importlib.import_module(f"{self.module}.service"), self.cls)


SERVICES: tuple[Entry, ...] = (
    Entry(name="sim", module="reach.services.sim", cls="SimService", per_sim=True),
    Entry(name="babbler", module="reach.services.babbler", cls="BabblerService"),
    Entry(name="learner", module="reach.services.learner", cls="LearnerService"),
    Entry(name="planner", module="reach.services.planner", cls="PlannerService"),
    Entry(name="reacher", module="reach.services.reacher", cls="ReacherService"),
    Entry(name="evaluator", module="reach.services.evaluator", cls="EvaluatorService"),
)


def supervised() -> tuple[str, ...]:
    """The services ``reach up --only`` can pick (the sims always run)."""
    return tuple(e.name for e in SERVICES if not e.per_sim)


@dataclass(frozen=True, kw_only=True)
class Program:
    """One supervisord program: ``[program:<name>]`` running ``python -m <module> <args...>``."""

    name: str
    module: str
    args: tuple[str, ...]
    priority: int


def programs(sims: int, only: tuple[str, ...] | None = None) -> list[Program]:
    """The programs of a deployment: ``sims`` sims (ids 0..sims-1), then every other service, or
    those in ``only`` (("none",) or any tuple naming none of them: the sims alone)."""
    out: list[Program] = []
    for e in SERVICES:
        if e.per_sim:
            out += [Program(name=f"{e.name}-{i}", module=e.module, args=("--id", str(i)), priority=e.priority)
                    for i in range(sims)]
        elif only is None or e.name in only:
            out.append(Program(name=e.name, module=e.module, args=(), priority=e.priority))
    return out


# --- key documentation --------------------------------------------------------------------------

def summarize(spec: Any, depth: int = 0) -> str:
    """A one-line summary of a schema or field spec: ``name: (*, 10)``, ``name?`` for optional,
    ``a | b`` for exactly one of; nested maps list their field names only."""
    if isinstance(spec, codec.Schema):
        if depth >= 1:
            names = [*spec.required, *(f"{k}?" for k in spec.optional if k not in spec.one_of)]
            return "{" + ", ".join(names + ([" | ".join(spec.one_of)] if spec.one_of else [])) + "}"
        fields = [f"{k}: {summarize(v, depth + 1)}" for k, v in spec.required.items()]
        fields += [f"{k}?: {summarize(v, depth + 1)}" for k, v in spec.optional.items() if k not in spec.one_of]
        if spec.one_of:
            fields.append(" | ".join(f"{k}: {summarize(spec.optional[k], depth + 1)}" for k in spec.one_of))
        return "{" + ", ".join(fields) + "}"
    if isinstance(spec, codec.Array):
        return "(" + ", ".join("*" if s is None else str(s) for s in spec.shape) + ("," if len(spec.shape) == 1 else "") + ")"
    if isinstance(getattr(spec, "summary", None), str):  # a field spec that says how it reads
        return spec.summary
    if isinstance(spec, codec.Scalar):
        if spec.choices is not None:
            return "|".join(str(c) for c in spec.choices)
        return spec.type.__name__
    return "any"


def key_rows(sim_id: str = "<id>") -> list[tuple[str, str, str, str]]:
    """(key, kind, schema summary, service) for every declared key; sims with id ``sim_id``."""
    classes = [(e.name, e.load()) for e in SERVICES]
    publisher = {k: name for name, cls in classes for k in cls.publishes(sim_id)}
    rows = []
    for name, cls in classes:
        rows += [(k, "queryable", summarize(schema), name) for k, (schema, _) in cls.queryables(sim_id).items()]
        rows += [(k, "publisher", summary, name) for k, summary in cls.publishes(sim_id).items()]
        for k in cls.subscribes(sim_id):
            who = publisher.get(k) or publisher.get(k.replace("*", sim_id))  # reach/sim/*/state: every sim's
            rows.append((k, "subscriber", f"as the {who} publishes it" if who else "", name))
    return rows


def keys_table() -> str:
    """The keys table as markdown (README, between <!-- keys:begin --> and <!-- keys:end -->)."""
    def cell(text: str, code: bool) -> str:
        text = text.replace("|", "\\|")  # a bare | would end the table cell
        return f"`{text}`" if code and text else text

    lines = ["| key | kind | message | service |", "| --- | --- | --- | --- |"]
    lines += [f"| `{k}` | {kind} | {cell(summary, kind == 'queryable')} | {svc} |"
              for k, kind, summary, svc in key_rows()]
    return "\n".join(lines) + "\n"
