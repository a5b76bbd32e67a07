"""python -m reach.services.learner: the learner service (reach.services.learner.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.learner.service import LearnerService


def main() -> None:
    service_main(LearnerService)


if __name__ == "__main__":
    main()
