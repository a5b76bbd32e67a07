"""The obstacle experiment's scenes, as data: five scenes placed on the babbling arc, and which
reaches of a test set each one stands in the way of. Pure; no I/O.

Every obstacle is given relative to the point of the arc at the scene's angle ``arc_deg``
(centres, capsule ends: offsets (3,) m in chest axes: x forward, y left, z up); ``scene(cfg)``
puts it on the configured arc. Where the arm is (babbled starts, arc radius 0.5 m at z 0.084 m,
shoulder at (0, 0.185, 0.234), elbow below the arc plane near x 0.11, wrist ~0.39 m out at z
0.033 m, palm 1 cm below the hand's height... see shared/babbling/task.py): every scene leaves
the arm free at every babbled start (``usable_starts`` checks it) and sits between two of them,
so that a reach from a start on one side of ``arc_deg`` to a goal on the other side has to pass
it (``straddling``). The palm geom reaches ~5 cm beyond the hand point, so an obstacle on the arc
does not fit between two neighbouring starts (12 deg, 10.5 cm apart): it sits AT a babbled start,
which it rules out (``usable_starts``), 10.5 cm from the starts on either side.

  box     a 5 cm cube on the arc (at the start at 8.6 deg)
  wall    a 2 cm thin plate across the arc (at 8.6 deg), from 12 cm below the arc plane to 2 cm
          above it: the hand has to go over it (mid-height)
  pillar  a vertical capsule of 2.5 cm radius through the arc (at the start at 32.9 deg), 80 cm
          tall: around it, not over it
  shelf   a horizontal board 4 cm above the arc plane over the arc from about -24 to 4 deg (the
          starts at -15.7 and -3.6 deg under it): the hand must keep low under it
  gap     two thin plates across the arc (at 8.6 deg) with an 8.5 cm slot between them around
          the hand's and the wrist's height: through the slot
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reach.shared.babbling import task
from reach.shared.body.scene import DEFAULT_MARGIN_M, Scene, scene_from_obstacles
from reach.shared.config import Config
from reach.shared.evaluation import tuning


# The learned planners' clearances in the obstacle experiment (m): how far every obstacle is grown
# when the planner decides which neurons are inhibited (shared/planning/inhibition.py), tried
# largest first down the ladder (plan.clearance_ladder) until a plan reaches. Chosen by `reach tune
# --obstacles [--arm]` on the validation goals (babble.validation_seed 1001: 1200 on-arc goals,
# E8's pairs, the first 60 per scene, 300 reaches per clearance), by the share of reaches that
# reached their goal group without an arm-obstacle contact and ended within 2 cm, over the
# descending ladders of 1-3 clearances of tuning.CLEARANCE_GRID (docs/measurements/hand_clearance.md),
# on models learned with AE_SETTING: planner (the paper's layout: the map knows the hand)
# 0.08 -> 0.05 -> 0.03 m, 62.3 %, 12.8 % of the executed reaches collided; planner-arm (ae.vision =
# arm: the map knows elbow and wrist too, and plan.body = template puts the arm's links and palm on
# them, shared/planning/body_template.py) 0.08 -> 0.01 -> 0 m, 76.3 %, 3.1 % collided.
# Earlier choices on the same goals, in the same page: with the autoencoder's default 3000 updates
# planner 0.05 -> 0.03 -> 0.02 m (61.0 %, 23.1 % collided) and planner-arm 0.02 -> 0.01 -> 0 m (65.0 %,
# 4.6 %); planner-arm with the points body (the chain grown by the clearance alone) 0.05 -> 0.03 ->
# 0.01 m, 67.0 %, but 17.7 % collided: the template is planner-arm's body because the first
# goal is the collisions.
HAND_CLEARANCE_M, HAND_LADDER_M = 0.03, (0.08, 0.05)
ARM_CLEARANCE_M, ARM_LADDER_M = 0.0, (0.08, 0.01)  # ARM_LADDER_M: the decoder's body (planner-arm until the forward body)
# Then each ladder runs first with every neuron's clearance grown by 0.35 x its body error (the
# largest miss between the body seen while it fired in babbling and the body it predicts,
# shared/learning/body_error.py), then as above (plan.error_ladder). Chosen by the same tune on the
# same validation reaches, with the ladders above, among tuning.ERROR_GRID: the fewest collided
# within 1 % of the most successes (tuning.error_choice). planner-arm: successes 76.3 -> 77.0 %,
# collided 3.8 -> 1.1 % of the executed reaches; planner: 62.3 -> 63.3 %, 12.8 -> 7.1 %
# (docs/measurements/hand_clearance.md, section "The body error").
HAND_ERROR_LADDER = ARM_ERROR_LADDER = (0.35,)
# Both planners' autoencoders train 4x longer than the default (3000 updates): on the validation
# goals, with each body's own ladder, planner-arm's successes rose from 65.0 to 76.3 % and its
# collisions fell from 4.6 to 3.1 %, planner's 61.0 -> 62.3 % and 23.1 -> 12.8 % (the same tune);
# its decoded elbow, wrist and hand lie 1.00 cm (median) from where FK puts them at the decoded
# joints, against 1.06. The candidates, planner-arm on the same validation pairs with the ladder of
# the time (0.02 -> 0.01 -> 0 m), successes of 300 (benchmarks/measure_template_error.py, sections
# template_error_ae3000 / _hidden128 / _ae12000 / _ae30000 of docs/benchmarks.md): 3000 updates
# 195, hidden [128, 64] 215, 12000 updates 226, 30000 updates 205 (0.84 cm, but fewer reach).
AE_SETTING = "ae.max_updates=12000"


def _settings(clearance: float, ladder: tuple[float, ...], error: tuple[float, ...]) -> tuple[str, ...]:
    """The --set overrides of a clearance, the ladder above it and an error ladder (as tune writes them)."""
    return (*tuning.ladder_settings([*ladder, clearance]), tuning.error_settings(error))


HAND_SETTINGS = _settings(HAND_CLEARANCE_M, HAND_LADDER_M, HAND_ERROR_LADDER)  # among E8's fixed settings
# planner-arm (services/evaluator/obstacles.py): its model learned with ae.vision = arm, after E8's
# planner-arm plans on the body of a forward model learned from the babbled samples
# (shared/learning/forward_model.py) instead of the decoder's: on the validation pairs (E8's first 100
# per scene, the ladders above) its executed reaches collided in 5 of 456 plans instead of 14 of 445 and
# succeeded in 400 of 500 instead of 385 (benchmarks/measure_forward_model.py, section forward_model of
# docs/benchmarks.md). With that body the tune pooled over babbling seeds 1-3 (`reach tune --obstacles
# --arm --seeds 1,2,3`, docs/measurements/tune-arm-forward-pooled.json) chose 0.01 -> 0 m with the error
# ladder [0.35]: 76.7 % of its 900 validation reaches succeeded and 1.5 % of the executed collided, where
# the same tune on the decoder's body chose 0.05 -> 0.01 -> 0 m with [0.5] at 73.6 % and 3.0 %
# (tune-arm-pooled.json).
FORWARD_SETTINGS = ("ae.body_model=forward", "plan.body_source=forward")
ARM_FORWARD_LADDER_M, ARM_FORWARD_ERROR_LADDER = (0.01,), (0.35,)  # E8's planner-arm then (one palm layer)
# Its template's palm then became two layers of 7 x 7 spheres of a quarter of the palm's thickness
# (plan.palm_layers, shared/planning/body_template.py): one layer of the half thickness rounds the box's
# corners off by 1.5 cm, and the palm touched through the gap where the template said 1.0-1.9 cm. On the
# validation pairs of babbling seeds 1-3 (benchmarks/measure_palm_layers.py, section palm_layers) the
# executed reaches collided in 0 of 1320 plans instead of 18 of 1347, and succeeded in 1137 of 1500
# instead of 1164. With it the pooled tune (docs/measurements/tune-arm-palm-pooled.json) chose the
# plain margin, no ladder and no error ladder: 78.4 % of its 900 validation reaches succeeded and 0.4 %
# of the executed collided.
PALM_SETTINGS = ("plan.palm_grid=7", "plan.palm_layers=2")
ARM_PALM_LADDER_M: tuple[float, ...] = ()
ARM_PALM_ERROR_LADDER: tuple[float, ...] = ()
ARM_SETTINGS = ("ae.vision=arm", "plan.body=template", *FORWARD_SETTINGS, *PALM_SETTINGS,
                *_settings(ARM_CLEARANCE_M, ARM_PALM_LADDER_M, ARM_PALM_ERROR_LADDER))


@dataclass(frozen=True, kw_only=True)
class SceneSpec:
    """One scene: ``obstacles`` in the wire form with centres / ends relative to the arc point at
    ``arc_deg`` (deg); ``margin`` m, the planning clearance."""

    name: str
    arc_deg: float
    obstacles: tuple[dict, ...]
    margin: float = DEFAULT_MARGIN_M
    what: str = ""

    def scene(self, cfg: Config) -> Scene:
        """The scene on the arc of ``cfg`` (chest frame, m)."""
        p = task.arc_point(cfg, self.arc_deg)

        def at(v) -> list[float]:
            return (p + np.asarray(v, float)).tolist()

        placed = []
        for o in self.obstacles:
            (kind, body), = o.items()
            body = dict(body)
            for k in ("centre", "from", "to"):
                if k in body:
                    body[k] = at(body[k])
            placed.append({kind: body})
        return scene_from_obstacles(placed, self.margin)


SCENES: tuple[SceneSpec, ...] = (
    SceneSpec(name="box", arc_deg=8.57, what="a 5 cm cube on the arc",
              obstacles=({"box": {"centre": [0.0, 0.0, 0.0], "half_size": [0.025, 0.025, 0.025]}},)),
    SceneSpec(name="wall", arc_deg=8.57, what="a thin plate across the arc, top 2 cm above it",
              obstacles=({"box": {"centre": [0.02, 0.0, -0.05], "half_size": [0.08, 0.01, 0.07]}},)),
    SceneSpec(name="pillar", arc_deg=32.86, what="a vertical capsule, r 2.5 cm, through the arc",
              obstacles=({"capsule": {"from": [0.0, 0.0, -0.35], "to": [0.0, 0.0, 0.45], "radius": 0.025}},)),
    SceneSpec(name="shelf", arc_deg=-10.0, what="a board 4 cm above the arc plane",
              obstacles=({"box": {"centre": [0.0, 0.0, 0.05], "half_size": [0.12, 0.12, 0.01]}},)),
    SceneSpec(name="gap", arc_deg=8.57, what="two plates across the arc, an 8.5 cm slot between them",
              obstacles=({"box": {"centre": [0.01, 0.0, -0.144], "half_size": [0.09, 0.01, 0.08]}},
                         {"box": {"centre": [0.01, 0.0, 0.101], "half_size": [0.09, 0.01, 0.08]}})),
)


def by_name() -> dict[str, SceneSpec]:
    return {s.name: s for s in SCENES}


def usable_starts(checker_valid, q_starts: np.ndarray) -> np.ndarray:
    """(S,) bool: the starts (S, 5) rad at which the arm is clear of the scene (plus the margin);
    checker_valid: q (5,) -> bool (collision.CollisionChecker.is_valid)."""
    return np.array([bool(checker_valid(q)) for q in np.asarray(q_starts, float)])


def straddling(cfg: Config, spec: SceneSpec, q_start_degs: np.ndarray, start_id: np.ndarray,
               goals: np.ndarray, scene: Scene) -> np.ndarray:
    """Indices (k,) of the reaches the scene stands in the way of: the start's arc angle
    (q_start_degs[start_id], deg) and the goal's (goals (n, 3) m) on opposite sides of
    ``spec.arc_deg``, the goal not inside an obstacle (plus the margin)."""
    g_deg = task.arc_deg_of(cfg, np.asarray(goals, float))
    s_deg = np.asarray(q_start_degs, float)[np.asarray(start_id, np.int64)]
    across = (s_deg - spec.arc_deg) * (g_deg - spec.arc_deg) < 0
    free = ~scene.inside(np.asarray(goals, float))
    return np.flatnonzero(across & free)
