"""python -m reach.services.babbler: the babbler service (reach.services.babbler.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.babbler.service import BabblerService


def main() -> None:
    service_main(BabblerService)


if __name__ == "__main__":
    main()
