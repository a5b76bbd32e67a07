"""Command-line options every service shares: --config FILE and --set section.key=value."""

from __future__ import annotations

import argparse

from reach.shared import config


def add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="TOML file with configuration overrides")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one configuration value (repeatable)")


def load_config(args: argparse.Namespace) -> config.Config:
    return config.load(args.config, args.set)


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
