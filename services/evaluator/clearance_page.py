"""docs/measurements/hand_clearance.md, generated from the seven tune records beside it
(``reach tune --obstacles [--arm]``, trimmed of their list of every reach): every number on the
page comes from them. ``python -m reach.services.evaluator.clearance_page`` rewrites the page;
tests/unit/test_tuning.py checks that the page in the repo is what this writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from reach.shared.evaluation.tuning import ladder_settings

DOCS = Path(__file__).resolve().parents[2] / "docs" / "measurements"


def pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}"


def pct1(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def table(r: dict[str, Any], scenes: list[str]) -> str:
    ps = {(t['scene'], t['clearance']): t for t in r['clearance']['per_scene']}
    rows = ["| clearance (m) | " + " | ".join(scenes) + " | all five |", "|---" * (len(scenes) + 2) + "|"]
    for t in r['clearance']['trials']:
        c = t['clearance']
        cells = [f"{pct(ps[(s, c)]['collided'])} / {pct(ps[(s, c)]['reached'])} / {pct(ps[(s, c)]['success'])}" for s in scenes]
        tot = f"{pct1(t['collided'])} / {pct1(t['reached'])} / {pct1(t['success'])}"
        b = c == r['clearance']['choice']
        rows.append(f"| {'**' if b else ''}{c:g}{'**' if b else ''} | " + " | ".join(cells) + f" | {'**' if b else ''}{tot}{'**' if b else ''} |")
    return "\n".join(rows)


def ladders(r: dict[str, Any], k: int = 6) -> str:
    rows = ["| ladder (m, tried in this order) | collided % | reached % | success % |", "|---|---|---|---|"]
    for t in r['ladder']['trials'][:k]:
        rows.append(f"| {' -> '.join(f'{c:g}' for c in t['ladder'])} | {pct1(t['collided'])} | {pct1(t['reached'])} | {pct1(t['success'])} |")
    return "\n".join(rows)


def single(r: dict[str, Any]) -> dict[str, Any]:
    """r's trial at its chosen single clearance."""
    return trial_at(r, r['clearance']['choice'])


def trial_at(r: dict[str, Any], c: float) -> dict[str, Any]:
    """r's single-clearance trial at c m."""
    return next(t for t in r['clearance']['trials'] if t['clearance'] == c)


def findings(H: dict[str, Any], A: dict[str, Any]) -> list[str]:
    """The page's bullets, every number and every comparison computed from the records."""
    c = H['clearance']['choice']
    hs, as_ = trial_at(H, c), trial_at(A, c)
    hl, al = H['ladder']['trials'][0], A['ladder']['trials'][0]
    ratio = as_['collided'] / hs['collided'] if hs['collided'] else float('nan')
    out = [f"- At {c:g} m (the planner's single choice) the arm map's executed reaches touch an obstacle in "
           f"{pct1(as_['collided'])} % against {pct1(hs['collided'])} % ({ratio:.2f} times as often); they reach "
           f"their goal group in {pct1(as_['reached'])} % against {pct1(hs['reached'])} %.",
           f"- Successes: {pct1(as_['success'])} % against {pct1(hs['success'])} % at {c:g} m; with their ladders "
           f"{pct1(al['success'])} % against {pct1(hl['success'])} %, colliding in {pct1(al['collided'])} % of the "
           f"executed reaches against {pct1(hl['collided'])} %."]
    meets = [(name, t) for name, r in (("planner", H), ("planner-arm", A))
             for t in r['clearance']['trials'] + r['ladder']['trials']
             if t['collided'] is not None and t['collided'] <= 0.02 and t['reached'] >= 0.9]
    n_lad = min(len(H['ladder']['trials']), len(A['ladder']['trials']))  # the records keep the best ones
    out.append(f"- No single clearance and none of the {n_lad} best ladders of either map gives both collisions "
               "<= 2 % and reaches >= 90 % on these goals." if not meets else
               "- Collisions <= 2 % with reaches >= 90 % on these goals: " + "; ".join(
                   f"{name} {t.get('ladder', t.get('clearance'))}" for name, t in meets) + ".")
    ps = A['clearance']['per_scene']
    clean = [t['clearance'] for t in A['clearance']['trials']
             if all(not x['collided'] for x in ps if x['clearance'] == t['clearance'])]
    if clean:
        c0 = min(clean)
        out.append(f"- From {c0:g} m on the arm map touches nothing in any scene, but then only "
                   f"{pct1(trial_at(A, c0)['reached'])} % of its plans reach.")
    for name, r in (("planner", H), ("planner-arm", A)):
        lad = r['ladder']['trials'][0]
        top = trial_at(r, lad['ladder'][0])
        out.append(f"- {name}'s ladder reaches in {pct1(lad['reached'])} % and collides in {pct1(lad['collided'])} % "
                   f"of the executed reaches; its largest clearance alone ({lad['ladder'][0]:g} m) "
                   f"{pct1(top['reached'])} % and {pct1(top['collided'])} %: the fallbacks buy reaches with "
                   "collisions." if lad['collided'] > (top['collided'] or 0) and lad['reached'] > top['reached'] else
                   f"- {name}'s ladder reaches in {pct1(lad['reached'])} % and collides in {pct1(lad['collided'])} %.")
    return out


def ae_findings(H: dict[str, Any], A: dict[str, Any], H0: dict[str, Any], A0: dict[str, Any]) -> list[str]:
    """Bullets comparing the autoencoder's training: the records H, A (E8's) against H0, A0 (3000 updates)."""
    out = []
    for name, r, r0 in (("planner", H, H0), ("planner-arm", A, A0)):
        t, t0 = r['ladder']['trials'][0], r0['ladder']['trials'][0]
        out.append(f"- {name} with {', '.join(f'`{f}`' for f in r['setup']['fixed'] if f.startswith('ae.max_updates')) or 'the same autoencoder'}"
                   f" (its ladder {' -> '.join(f'{c:g}' for c in t['ladder'])} m) succeeds in {pct1(t['success'])} % against "
                   f"{pct1(t0['success'])} % with the default 3000 updates ({' -> '.join(f'{c:g}' for c in t0['ladder'])} m), "
                   f"collides in {pct1(t['collided'])} % against {pct1(t0['collided'])} % and reaches in "
                   f"{pct1(t['reached'])} % against {pct1(t0['reached'])} %.")
    return out


def body_findings(A: dict[str, Any], P: dict[str, Any]) -> list[str]:
    """Bullets comparing planner-arm's two bodies on the same autoencoder: the template (A) and the points (P)."""
    al, pl = A['ladder']['trials'][0], P['ladder']['trials'][0]
    fewer = pl['collided'] / al['collided'] if al['collided'] else float('inf')
    return [f"- With the default 3000 updates, planner-arm with the template ({' -> '.join(f'{c:g}' for c in al['ladder'])} m) collides in "
            f"{pct1(al['collided'])} % of the executed reaches against {pct1(pl['collided'])} % with the points "
            f"({' -> '.join(f'{c:g}' for c in pl['ladder'])} m; {fewer:.1f} times as often), reaches in "
            f"{pct1(al['reached'])} % against {pct1(pl['reached'])} % and succeeds in {pct1(al['success'])} % against "
            f"{pct1(pl['success'])} %.",
            "- The rule above picks each body's ladder by its successes, and a collision counts as much as a "
            "plan that does not reach. Which body planner-arm runs is chosen by the collisions, the issue's "
            "first goal: " + ("the template's." if al['collided'] < pl['collided'] else "the points'.")]


def page(H: dict[str, Any], A: dict[str, Any], P: dict[str, Any], H0: dict[str, Any], A0: dict[str, Any],
         HE: dict[str, Any], AE: dict[str, Any]) -> str:
    """The page from the tune records: H planner's and A planner-arm's (plan.body = template), with
    E8's autoencoder; H0, A0 the same with the default 3000 updates; P planner-arm with the points
    body and 3000 updates (the earlier planner-arm); HE, AE the later tunes with the error ladder."""
    scenes = H["setup"]["scenes"]
    out = []
    out.append(f"""# The obstacle experiment's clearances: how they were chosen

`plan.hand_clearance` (m) grows every obstacle by that much when the planner decides which
neurons are inhibited (`shared/planning/inhibition.py`); `plan.clearance_ladder` lists larger
clearances that are tried first: the planner plans with the largest, and when that plan does not
reach its goal group (or the grown obstacles leave no start or goal neuron) it plans again with the
next, `plan.hand_clearance` last (`ReachPlanner.plan`). More clearance means fewer collisions and
more failed plans; the ladder takes as much clearance as the map allows for each reach.

E8 runs two learned planners, and each has its own clearances:
- `planner`, on a model of the paper's layout: the map predicts the hand point only, so its body is
  that point;
- `planner-arm`, on a model learned with `ae.vision = "arm"` from the same episodes: the map
  predicts the elbow and wrist too. Its body (`plan.body`) is either the **points**, the chain
  shoulder - elbow - wrist - hand with a point every 4 cm at most, or the **template**: the arm's
  shape put on those points, spheres of the upper arm's and forearm's radius along them and a
  grid of spheres filling the palm box, oriented by elbow, wrist and hand
  (`shared/planning/body_template.py`). With the points the clearance has to stand for the palm's
  9 cm width; with the template it stands for the map's prediction error. E8 runs the template.

All were chosen today (2026-12-20) with today's plan defaults, on the validation goals; the
earlier choice (0.03 m for `planner`, 2026-12-18, earlier plan defaults) is in git history. E8's
models train their autoencoder for `ae.max_updates = 12000` (4x the default), chosen on the same
goals among 3000, 12000 and 30000 updates and a wider encoder (docs/benchmarks.md, sections
template_error_ae*; the last section here compares the ladders with 3000 and 12000 updates); the
records with the default 3000 updates are kept beside them.

## Seeds

- seed 1: the training babbling (2400 eight-start trajectories, `{H['setup']['dataset']}`). The
  models are learned from it with E8's fixed settings except the clearances (`planner`:
  {', '.join(f'`{f}`' for f in H['setup']['fixed'])}; `planner-arm`: {', '.join(f'`{f}`' for f in A['setup']['fixed'])};
  with the points body {', '.join(f'`{f}`' for f in P['setup']['fixed'])}).
- seed 1001 (`babble.validation_seed`): the goals everything on this page was chosen on: 1200
  on-arc goals from the eight babbled starts (`{H['setup']['validation_set']}`), E8's own pairs
  (`obstacles.reach_pairs`: start and goal on opposite sides of the scene, the goal outside it, the
  arm clear of it at the start), the first {H['setup']['reaches_per_scene']} of each scene.
- seed 3001 (`babble.test_seed`): E8's reported numbers only. No test goal was looked at while
  choosing.

## Procedure: `reach tune --obstacles [--arm]`

    REACH_HOME=H reach tune --obstacles --out runs/tune-obstacles
    REACH_HOME=H reach tune --obstacles --arm --out runs/tune-obstacles-arm

(services/evaluator/tune.py `tune_obstacles`; the rules are in shared/evaluation/tuning.py.) For
each clearance of the grid ({', '.join(f'{c:g}' for c in H['clearance']['grid'])} m) and each of E8's five
scenes, every pair is planned in the default mode with the scene's obstacles inhibited, and the
plan is executed in the sim with the scene. A reach counts as a **success** when the plan reached
its goal group, the executed reach had no arm-obstacle contact, and it ended within 2 cm of the
goal. A plan that fails counts as no success.

Two choices are made from the same reaches:
- the single clearance with the highest share of successes over all 300 reaches (the five scenes
  pooled), ties to the smaller (`clearance_choice`);
- the ladder of 1-3 clearances of the grid, tried largest first, with the highest share of
  successes, ties to the shorter (`ladder_choice`). A ladder's outcome on a pair is the record of
  its first clearance whose plan reached (else its last's): exact, since plans and executions
  are deterministic and the planner returns the first plan of the ladder that reaches.

The ladder is what `set` applies and what E8 runs with. Runs: `planner` {H['seconds']:.0f} s (model
{H['setup']['model']}), `planner-arm` {A['seconds']:.0f} s (model {A['setup']['model']}), with the points
{P['seconds']:.0f} s (model {P['setup']['model']}), with the sets already babbled. The records are
[tune-hand-clearance.json](tune-hand-clearance.json), [tune-arm-clearance.json](tune-arm-clearance.json),
[tune-hand-3000-clearance.json](tune-hand-3000-clearance.json), [tune-arm-3000-clearance.json](tune-arm-3000-clearance.json)
and [tune-arm-points-clearance.json](tune-arm-points-clearance.json) (without the run's list of every reach).
""")
    for name, r in (("planner (the map knows the hand)", H),
                    ("planner-arm (the map knows elbow, wrist and hand; the template body)", A),
                    ("planner, the autoencoder's default 3000 updates", H0),
                    ("planner-arm, the template body, 3000 updates", A0),
                    ("planner-arm with the points body, 3000 updates (before 2026-12-20 evening)", P)):
        s = single(r)
        out.append(f"""## {name}

Each cell: collided % (of the executed reaches) / reached % / success %, 60 reaches per scene.

{table(r, scenes)}

Single clearance: **{r['clearance']['choice']:g} m**, {100*s['success']:.1f} % success. The best ladders:

{ladders(r)}

**Chosen: {' -> '.join(f'{c:g}' for c in r['ladder']['choice'])} m** ({100*r['ladder']['score']:.1f} % success); apply it with
{' '.join(f'`--set {x}`' for x in ladder_settings(r['ladder']['choice']))}.
""")
    out.append("## What the tables say\n\n" + "\n".join(findings(H, A) + body_findings(A0, P) + ae_findings(H, A, H0, A0)) + "\n")
    out.append(error_section(H, A, HE, AE))
    return "\n".join(out)


def error_section(H: dict[str, Any], A: dict[str, Any], HE: dict[str, Any], AE: dict[str, Any]) -> str:
    """The section on plan.error_ladder, from the two later tune records HE (planner) and AE
    (planner-arm), whose first stages repeat H's and A's (checked here: the same ladder)."""
    for r, r0 in ((HE, H), (AE, A)):
        if r['ladder']['choice'] != r0['ladder']['choice'] or r['ladder']['score'] != r0['ladder']['score']:
            raise ValueError(f"the error tune of {r['setup']['method']} chose another clearance ladder than the records above")
    rows = ["| error ladder (x the body error) | planner: collided % / reached % / success % | planner-arm |", "|---|---|---|"]
    he, ae = ({tuple(t['error_ladder']): t for t in r['error_ladder']['trials']} for r in (HE, AE))
    for k in he:
        cell = [f"{pct1(t['collided'])} / {pct1(t['reached'])} / {pct1(t['success'])}" for t in (he[k], ae[k])]
        cell = [f"**{c}**" if tuple(r['error_ladder']['choice']) == k else c for c, r in zip(cell, (HE, AE))]
        rows.append(f"| {' -> '.join(f'{x:g}' for x in k) + ' -> 0' if k else 'none (0 only)'} | " + " | ".join(cell) + " |")
    bullets = []
    for name, r in (("planner", HE), ("planner-arm", AE)):
        e = r['error_ladder']
        t0 = next(t for t in e['trials'] if not t['error_ladder'])
        t = next(t for t in e['trials'] if t['error_ladder'] == e['choice'])
        spread = e.get("body_error_cm")  # kept when the tune ran in process (its model at hand)
        spread = (f", body error median {spread['median']:.2f} cm, p90 {spread['p90']:.2f}, p99 {spread['p99']:.2f}"
                  if spread else "")
        bullets.append(f"- {name} (model {r['setup']['model']}{spread}): "
                       f"**{' -> '.join(f'{x:g}' for x in e['choice'])} -> 0**; successes {pct1(t0['success'])} -> "
                       f"{pct1(t['success'])} %, collided {pct1(t0['collided'])} -> {pct1(t['collided'])} % of the "
                       f"executed reaches, reached {pct1(t0['reached'])} -> {pct1(t['reached'])} % ({r['seconds']:.0f} s).")
    return f"""## The body error: each neuron's clearance grown by its own miss (`plan.error_ladder`)

Why: on these validation pairs the learned planners' collisions are grazes (the deepest
penetration 0.1-1.0 mm at the median, per scene), and many (30 of planner's 34, 5 of planner-arm's
10) are at a path neuron whose own decoded joints touch the obstacle although the body it predicts
was clear of it: there the map's prediction is off by more than the clearance (section
collision_causes of docs/benchmarks.md, `benchmarks/measure_collision_causes.py`, forward
kinematics as a diagnostic outside the planner). A uniform clearance that large leaves the
pillar's pairs without a path (the tables above: from 0.02 m planner-arm reaches 62 % there).

So the learner keeps, per connected neuron, its **body error**: the largest distance, over the
babbled samples that fired it (Alg. 1's top phi) and over its body's points (the hand; for the
arm map also elbow and wrist), between where the camera saw the point and where the neuron
predicts it (`shared/learning/body_error.py`, `Model.body_error`). No forward kinematics: it is
what babbling showed. `plan.error_ladder = [k, ...]` runs the whole clearance ladder first with
each neuron's clearance grown by k times its own error (largest k first), then as before
(`ReachPlanner.plan`; the reply's `error_kappa` says which).

Procedure: the last stage of the same `reach tune --obstacles [--arm]`. With the ladder chosen
above (the tune's first stages gave the same choices and shares as the records above), every
error ladder of `tuning.ERROR_GRID` plans all 300 validation reaches as E8 plans them (the entry
move included, so the row "none" differs a little from the ladder's share above) and executes
them with the scene. The rule (`tuning.error_choice`): the fewest collided among the error ladders
within 1 % of the most successes, ties to the first listed. It was set after a first look at
these reaches, which is also when 0.35 and 0.75 joined the grid; every figure here is on
validation goals, none on the test goals. The choice was made by the tune's first run (2026-12-21
07:50-07:56 UTC, records written 07:52:30 and 07:55:51), before E8 ran on the test goals (started
07:56:11); the records here are its second run (08:02-08:08), made to keep the body error's
spread, and its trials are the first run's, share for share (plans and executions are
deterministic). A difference of two or three successes
in 300 is within noise: the ladder was chosen for the collisions. Records:
[tune-hand-error.json](tune-hand-error.json), [tune-arm-error.json](tune-arm-error.json).

{chr(10).join(rows)}

{chr(10).join(bullets)}
"""


def load() -> tuple[dict[str, Any], ...]:
    return tuple(json.loads((DOCS / f"tune-{name}.json").read_text())
                 for name in ("hand-clearance", "arm-clearance", "arm-points-clearance", "hand-3000-clearance",
                              "arm-3000-clearance", "hand-error", "arm-error"))


if __name__ == "__main__":
    (DOCS / "hand_clearance.md").write_text(page(*load()))
