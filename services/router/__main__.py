"""The Zenoh router of a local deployment (python -m reach.services.router)."""

from __future__ import annotations

import argparse
import logging
import signal
import threading

import zenoh

from reach.services.common.cli_args import add_config_args, load_config
from reach.services.common.zenoh_io import setup_logging, zenoh_config


def main() -> None:
    p = argparse.ArgumentParser(prog="python -m reach.services.router", description=__doc__)
    add_config_args(p)
    p.add_argument("--zenoh-config", help="a router JSON5 file (e.g. deploy/zenoh-cluster.json5)")
    args = p.parse_args()
    cfg = load_config(args)
    setup_logging("router")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    zenoh.try_init_log_from_env()
    with zenoh.open(zenoh_config(cfg, "router", args.zenoh_config)):
        logging.getLogger("reach.router").info("router listening on %s", cfg.zenoh.router)
        while not stop.is_set():
            stop.wait(0.5)


if __name__ == "__main__":
    main()
