"""Command-line options: --config FILE and --set section.key=value (every service), flags typed by the
configuration field they set, and choices read lazily from a registry."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from reach.shared import config


def add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="TOML file with configuration overrides")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one configuration value (repeatable)")


def load_config(args: argparse.Namespace) -> config.Config:
    return config.load(args.config, args.set)


def add_flags(p: argparse.ArgumentParser, flags: dict[str, str], helps: dict[str, str] | None = None) -> None:
    """One option per flag of ``flags`` (flag name -> section.key, e.g. config.LEARN_FLAGS):
    ``--latent-dim`` for ``latent_dim``, typed and with the choices of the configuration field it
    sets; ``helps`` adds a word before the key in the help text. Default None: not given."""
    for flag, key in flags.items():
        section, name = key.split(".", 1)
        spec = config.specs(type(getattr(config.Config(), section)))[name]
        text = f"{(helps or {}).get(flag, '')} ({key}{', ' + spec.unit if spec.unit else ''})".strip()
        p.add_argument("--" + flag.replace("_", "-"), dest=flag, type=spec.type, choices=spec.choices, help=text)


class LazyChoices:
    """argparse choices read from their source only when needed (checking a value, printing
    help), so that building the parser imports nothing heavy. ``contains`` decides membership
    where it is not plain (case-insensitive names, aliases)."""

    def __init__(self, load: Callable[[], Iterable[Any]], contains: Callable[[Any], bool] | None = None) -> None:
        self._load, self._contains = load, contains

    def __contains__(self, value: Any) -> bool:
        return self._contains(value) if self._contains else value in tuple(self._load())

    def __iter__(self) -> Iterator[Any]:
        return iter(tuple(self._load()))


def service_main(cls) -> None:
    """The ``main()`` of every service class: parse --config/--set (and --id for a per-sim
    service), log, set torch's threads when the class asks, serve until SIGTERM."""
    from reach.services.common.zenoh_io import serve, setup_logging
    p = argparse.ArgumentParser(prog=f"python -m reach.services.{cls.name}", description=cls.description)
    if cls.per_sim:
        p.add_argument("--id", type=int, default=0)
    add_config_args(p)
    args = p.parse_args()
    setup_logging(f"{cls.name}-{args.id}" if cls.per_sim else cls.name)
    cfg = load_config(args)
    if cls.torch_threads is not None:
        import torch
        torch.set_num_threads(cls.torch_threads)
    serve(cls, cfg, args.id if cls.per_sim else "0")
