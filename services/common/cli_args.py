"""Command-line options every service shares: --config FILE and --set section.key=value."""

from __future__ import annotations

import argparse

from shared import config


def add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="TOML file with configuration overrides")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one configuration value (repeatable)")


def load_config(args: argparse.Namespace) -> config.Config:
    return config.load(args.config, args.set)
