"""python -m reach.services.sim --id N: one sim service (reach.services.sim.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.sim.service import SimService


def main() -> None:
    service_main(SimService)


if __name__ == "__main__":
    main()
