"""The schema of reach's configuration fields (shared/config.py): each field's bounds, unit and
label sit in its dataclass metadata (``field(default=6, metadata=bound(2, 10))``), an enumeration
is a ``Literal[...]`` type, and :func:`specs` reads both into a :class:`Spec` per field, which
checks a value (:meth:`Spec.check`), gives the CLI its choices (:func:`choices`) and the wire its
schema (``reach.shared.wire.codec.schema_of``). Apart from the sections themselves, so that the
sections' module is the parameters and their defaults only."""

from __future__ import annotations

import functools
import typing
from dataclasses import dataclass, fields
from typing import Any, Literal

from reach.shared.errors import BadRequest


class ConfigError(BadRequest):
    """A configuration key or value that does not fit the schema (a BadRequest: a ValueError too)."""


def meta(*, lo: float | None = None, hi: float | None = None, lo_open: bool = False, unit: str = "",
         label: str = "") -> dict[str, Any]:
    """Field metadata: bounds ``lo`` <= value <= ``hi`` (None: unbounded; ``lo_open``: lo < value),
    the ``unit``, and the ``label`` (a word or the paper's symbol) that error messages use."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "unit": unit, "label": label}


def bound(lo: float | None = None, hi: float | None = None, **kw: Any) -> dict[str, Any]:
    """``meta`` with the bounds first: ``field(default=6, metadata=bound(2, 10))``."""
    return meta(lo=lo, hi=hi, **kw)


@dataclass(frozen=True)
class Spec:
    """What one configuration field allows, read from its type and metadata (:func:`specs`)."""

    name: str
    type: type  # int, float, bool or str; tuple for the tuple fields (``item`` is their elements')
    choices: tuple[Any, ...] | None = None  # a Literal's values
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""
    label: str = ""  # the word or symbol error messages use
    item: type | None = None

    def check(self, value: Any, where: str) -> None:
        """Raise ConfigError (naming ``where``, i.e. section.key) if ``value`` is not allowed."""
        if self.choices is not None and value not in self.choices:
            raise ConfigError(f"{where}: unknown {self.label or 'value'} {value!r} "
                              f"({'|'.join(str(c) for c in self.choices)})", field=where)
        for v in (value if isinstance(value, tuple) else (value,)):
            if (self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo)
                    or self.hi is not None and v > self.hi):
                raise ConfigError(f"{where}: {self.label + ' ' if self.label else ''}must {self.bounds_text()}",
                                  field=where)

    def bounds_text(self) -> str:
        """``lie in 2..10``, ``be >= 1``, ``be > 0``, ``be <= 1``, ``lie in (0, 1]``."""
        if self.lo is not None and self.hi is not None:
            return f"lie in ({self.lo}, {self.hi}]" if self.lo_open else f"lie in {self.lo}..{self.hi}"
        if self.lo is not None:
            return f"be {'>' if self.lo_open else '>='} {self.lo}"
        return f"be <= {self.hi}"


@functools.cache
def specs(cls: type) -> dict[str, Spec]:
    """Field name -> Spec of a configuration dataclass, in field order."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in fields(cls):
        t, m = hints[f.name], f.metadata
        choices = item = None
        if typing.get_origin(t) is Literal:
            choices = typing.get_args(t)
            t = type(choices[0])
        elif typing.get_origin(t) is tuple:
            item, t = typing.get_args(t)[0], tuple
        out[f.name] = Spec(f.name, t, choices, m.get("lo"), m.get("hi"), m.get("lo_open", False),
                           m.get("unit", ""), m.get("label", ""), item)
    return out


def choices(cls: type, name: str) -> tuple[Any, ...]:
    """The values a Literal field allows, e.g. ``choices(PlanConf, "mode")``."""
    c = specs(cls)[name].choices
    if c is None:
        raise TypeError(f"{cls.__name__}.{name} is not an enumeration")
    return c
