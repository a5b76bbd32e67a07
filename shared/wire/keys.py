"""Every Zenoh key expression of reach, in one place.

    reach/sim/<id>/{execute,fk,reset,state,push}   queryables of one sim
    reach/sim/<id>/stream                     state samples while executing (telemetry)
    reach/sim/<id>/state                      also published: the streamed state, every control step
    reach/sim/<id>/command                    streamed commands (latest wins)
    reach/reacher/{goal,status}               the closed-loop reacher: set/change/stop a goal; its status
    reach/babbler/{run,progress,episode}      babble runs; progress; one message per stored episode
    reach/learner/{train,model,announce,progress,online}
    reach/planner/{plan,status}
    reach/evaluator/{run,progress}, reach/evaluator/metrics/<experiment>/<condition>/<test>
    reach/alive/<service>/<id>                liveliness tokens
"""

from __future__ import annotations

ROOT = "reach"


def sim(sim_id: int | str, what: str) -> str:
    assert what in ("execute", "fk", "reset", "state", "stream", "command", "push"), what
    return f"{ROOT}/sim/{sim_id}/{what}"


SIM_ANY_EXECUTE = f"{ROOT}/sim/*/execute"

BABBLER_RUN = f"{ROOT}/babbler/run"
BABBLER_PROGRESS = f"{ROOT}/babbler/progress"
BABBLER_EPISODE = f"{ROOT}/babbler/episode"

LEARNER_TRAIN = f"{ROOT}/learner/train"
LEARNER_MODEL = f"{ROOT}/learner/model"
LEARNER_ANNOUNCE = f"{ROOT}/learner/announce"
LEARNER_PROGRESS = f"{ROOT}/learner/progress"

PLANNER_PLAN = f"{ROOT}/planner/plan"
PLANNER_STATUS = f"{ROOT}/planner/status"

REACHER_GOAL = f"{ROOT}/reacher/goal"
REACHER_STATUS = f"{ROOT}/reacher/status"

EVALUATOR_RUN = f"{ROOT}/evaluator/run"
EVALUATOR_PROGRESS = f"{ROOT}/evaluator/progress"


def evaluator_metrics(experiment: str, condition: str, test: int | str) -> str:
    return f"{ROOT}/evaluator/metrics/{experiment}/{condition}/{test}"


ALIVE_ALL = f"{ROOT}/alive/**"


def alive(service: str, instance: int | str = 0) -> str:
    return f"{ROOT}/alive/{service}/{instance}"


def parse_alive(key: str) -> tuple[str, str]:
    """``reach/alive/sim/3`` -> ("sim", "3")."""
    parts = str(key).split("/")
    return parts[2], parts[3] if len(parts) > 3 else "0"
