"""The evaluator's run request checked whole before any work starts: a bad field is a
bad_request naming it (``conditions[1]``, ``seeds[0]``, ``out``), never an error halfway through
an experiment that has already babbled and learned (found by fuzzing, tests/service/test_fuzz.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reach.services.evaluator import runner
from reach.shared import config
from reach.shared.config import Config
from reach.shared.evaluation import obstacle_scenes, test_sets
from reach.shared.wire import codec

MAX_EPISODES = 100_000  # the babbler's bound on a dataset's size (services/babbler/service.py)


@dataclass(frozen=True)
class RunRequest:
    names: list[str]
    quick: bool
    out: Path
    conditions: list[Any] | None
    seeds: list[int] | None


def _scalar(v: Any) -> bool:
    return isinstance(v, (str, int, float)) and not isinstance(v, bool)


def check_condition(cfg: Config, exp: Any, cond: Any, where: str) -> None:
    """One condition of ``exp``: a value its variable takes (a config key's, a training size, a
    test set's label, a scene's name)."""
    if not _scalar(cond):
        raise codec.MessageError(where, f"expected a number or a name, got {type(cond).__name__}")
    if exp.variable == "train_size":
        if not isinstance(cond, int) or not 1 <= cond <= MAX_EPISODES:
            raise codec.MessageError(where, f"{exp.name} varies the training size: an integer in [1, {MAX_EPISODES}]")
    elif exp.variable == "test_set":
        labels = list(test_sets.SETS)
        if cond not in labels:
            raise codec.MessageError(where, f"{exp.name}: unknown test set {codec.short(repr(cond))}; one of {labels}")
    elif exp.variable == "scene":
        names = [s.name for s in obstacle_scenes.SCENES]
        if cond not in names:
            raise codec.MessageError(where, f"{exp.name}: unknown scene {codec.short(repr(cond))}; one of {names}")
    else:
        try:
            config.override(cfg, [*exp.fixed, f"{exp.variable}={cond}"])
        except config.ConfigError as e:
            raise codec.MessageError(where, f"{exp.name}: {e}") from None


def check_run(cfg: Config, req: dict[str, Any], default_out: Path | None = None) -> RunRequest:
    """The checked request: experiments resolved, conditions and seeds valid for them, the out
    folder made (an error naming ``out`` when it cannot be)."""
    names = req["experiments"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise codec.MessageError("experiments", "expected a non-empty list of names (E1..E6, E3, all)")
    quick = bool(req.get("quick", False))
    try:
        exps = runner.resolve(names, quick)
    except ValueError as e:
        raise codec.MessageError("experiments", codec.short(str(e), 300)) from None
    conditions = req.get("conditions")
    if conditions is not None:
        if not isinstance(conditions, list) or not conditions:
            raise codec.MessageError("conditions", "expected a non-empty list")
        for exp in exps.values():
            for i, c in enumerate(conditions):
                check_condition(cfg, exp, c, f"conditions[{i}]")
    seeds = req.get("seeds")
    if seeds is not None:
        if not isinstance(seeds, list) or not seeds:
            raise codec.MessageError("seeds", "expected a non-empty list of integers")
        for i, s in enumerate(seeds):
            if not isinstance(s, int) or isinstance(s, bool) or not 0 <= s < 2**32:
                raise codec.MessageError(f"seeds[{i}]", f"expected an integer in [0, 2^32), got {codec.short(repr(s))}")
    out = req.get("out")
    if out is not None and ("\x00" in out or not Path(out).is_absolute()):
        # a relative folder would resolve against the evaluator's working directory, which the
        # caller does not know ("../../../../etc" wrote a report into /etc: fuzzing found it)
        raise codec.MessageError("out", f"expected an absolute folder, got {codec.short(repr(out))}")
    try:
        path = Path(out).resolve() if out else Path(default_out or runner.default_out(names, quick)).resolve()
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as e:
        raise codec.MessageError("out", f"cannot make the run folder {codec.short(repr(out))}: {codec.short(e, 200)}") from None
    return RunRequest(names, quick, path, conditions, seeds)
