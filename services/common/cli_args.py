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


def service_main(name: str, description: str, build, torch_threads: int | None = None,
                 instance_arg: bool = False) -> None:
    """The ``main()`` of every service: parse --config/--set (and --id), log, build, serve.

    ``build(cfg)`` (or ``build(cfg, id)``) returns a Service; its optional ``close()`` hook runs
    after the loop ends. ``torch_threads``: set before building (1 on this 2-core machine).
    """
    from reach.services.common.zenoh_io import setup_logging
    p = argparse.ArgumentParser(prog=f"python -m reach.services.{name}", description=description)
    if instance_arg:
        p.add_argument("--id", type=int, default=0)
    add_config_args(p)
    args = p.parse_args()
    setup_logging(f"{name}-{args.id}" if instance_arg else name)
    cfg = load_config(args)
    if torch_threads is not None:
        import torch
        torch.set_num_threads(torch_threads)
    svc = build(cfg, args.id) if instance_arg else build(cfg)
    try:
        svc.run()
    finally:
        close = getattr(svc, "close_recorder", None)
        if close:
            close()
