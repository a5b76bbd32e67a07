"""python -m reach.services.planner: the planner service (reach.services.planner.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.planner.service import PlannerService


def main() -> None:
    service_main(PlannerService)


if __name__ == "__main__":
    main()
