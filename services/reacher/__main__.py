"""python -m reach.services.reacher: the closed-loop reacher (reach.services.reacher.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.reacher.service import ReacherService


def main() -> None:
    service_main(ReacherService)


if __name__ == "__main__":
    main()
