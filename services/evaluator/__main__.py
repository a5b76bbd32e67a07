"""python -m reach.services.evaluator: the evaluator service (reach.services.evaluator.service)."""

from __future__ import annotations

from reach.services.common.cli_args import service_main
from reach.services.evaluator.service import EvaluatorService


def main() -> None:
    service_main(EvaluatorService)


if __name__ == "__main__":
    main()
