"""The evaluator's rerun recording (RUN/recording.rrd): what a researcher opens to see a run.

Entities (one per experiment / condition / method / kind, never one per test goal, so that the
viewer loads a demo's recording in seconds); ``<exp>``, ``<cond>`` as in the report, escaped:

    world/scene/arc, world/scene/starts, world/scene/start_arms, world/scene/torso    static
    world/tests/<exp>/<cond>/target                    the current test's goal           (test)
    world/tests/<exp>/<cond>/<method>/executed          its executed hand path, m         (test)
    world/tests/<exp>/<cond>/<method>/planned           its planned hand path (planners)  (test)
    world/tests/<exp>/<cond>/planner/arm                the arm's links at every sample of the
                                                        planner's executed reach  (test, sample)
    world/map/body_error                                those neurons coloured by their body error
    world/map/neurons, world/map/beta, world/map/front, world/map/path, world/map/start,
    world/goal/region, world/target, world/hand/planned, world/hand/executed
                                                        one plan per condition with its map
                                                        activity (plan, plan_step, plan_frame)
    world/babble/<dataset>                              the training set's hand paths  (babble)
    metrics/<exp>/<cond>/<method>/<metric>              distance_cm and norm_jerk per test goal,
                                                        drawn as points (a scatter)      (test)
    metrics/<exp>/<cond>/<method>/<metric>_hist         their distribution: % of the test goals
                                                        per log10 bin, a BarChart       static
    metrics/<exp>/histograms                            the bins and counts (markdown)  static

Timelines: ``test`` (the test goals of the run, counted across conditions, the planner's first),
``sample`` (the arm's samples, counted across the recording), ``plan`` / ``plan_step`` /
``plan_frame`` (services/common/viz.py), ``babble`` (episode index). A blueprint lays it out:
the current test in 3D, the map activity in 3D, the babbling in 3D, per experiment the metrics'
distributions (a view per condition, the methods' bars side by side) and their scatters.
A condition's entities are cleared when the next condition starts, so the 3D view shows the
current test only.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from reach.services.common.viz import Recorder, colormap
from reach.services.evaluator import histogram
from reach.shared.body import kinematics

# the method colours of the figures (services/evaluator/figures.py), RGBA
COLORS = {"planner": (31, 119, 180, 255), "faithful": (255, 127, 14, 255), "oracle": (44, 160, 44, 255),
          "replay": (214, 39, 40, 255), "rrtconnect": (127, 127, 127, 255), "faithful-group": (188, 189, 34, 255),
          "nn": (148, 103, 189, 255), "lwlr": (140, 86, 75, 255), "corrected": (23, 190, 207, 255),
          "weighted": (227, 119, 194, 255), "planner-arm": (0, 0, 128, 255)}
COLOR_NAMES = {"planner": "blue", "faithful": "orange", "oracle": "green", "replay": "red", "rrtconnect": "grey",
               "faithful-group": "olive", "nn": "purple", "lwlr": "brown", "corrected": "cyan",
               "weighted": "pink", "planner-arm": "navy"}
ARM_TESTS = 100  # test goals per condition whose planner reach is drawn with the arm at every sample
# test goals per condition drawn one by one (target, hand paths, the per-test scatter points); the
# distributions hold every test. All 1200 of a demo's conditions took the web viewer here 50-54 s
# to load (17.8 MB); without their paths or without their scatter points 31-33 s each.
DRAWN_TESTS = 400
# methods whose hand paths per test are not drawn (their metrics are): weighted mode's paths are
# default mode's in about three plans of four and took 13 % of a full E6 recording (21.8 MB with them)
NO_PATHS = ("weighted",)
RECORDED_PLANS = 1  # plans per condition logged with their map activity (about 0.4 MB each)
PLAN_FRAMES, PLAN_POINTS = 20, 1000  # beta frames per recorded plan, neurons per frame
MAP_NEURONS = 3000  # the map's neurons drawn (a fixed subsample), in hand space
BODY_ERROR_RED_M = 0.05  # world/map/body_error: a neuron this far off the body (m) or more is drawn red
BABBLE_STRIDE = 2  # every second sample of a babbled hand path
# every second sample of a test's hand paths (10 Hz of smooth reaches; the last sample, where the
# distance is measured, always kept): paths are most of a demo's recording (6 per test goal)
PATH_STRIDE = 2
SHOULDER_L, SHOULDER_R, HEAD = (0.0, 0.185, 0.234), (0.0, -0.185, 0.234), (0.0, 0.0, 0.40)  # chest frame, m
log = logging.getLogger("reach.evaluator")
METRIC_UNITS = {"distance_cm": "end-effector distance (cm)", "norm_jerk": "norm jerk (unitless)"}
# the x axis of each metric's histogram (the bars sit at log10 of the value)
HIST_AXES = {"distance_cm": "log10(distance / cm)", "norm_jerk": "log10(norm jerk)"}


def part(name: Any) -> str:
    """One entity path part: a condition such as "held-out starts" or "|A'|=3", escaped."""
    import rerun as rr
    return rr.escape_entity_path_part(str(name))


def thin(path: np.ndarray, stride: int = PATH_STRIDE) -> np.ndarray:
    """Every ``stride``-th row of a path (T, 3) and its last row."""
    path = np.asarray(path)
    idx = np.r_[np.arange(0, len(path) - 1, stride), len(path) - 1] if len(path) else np.arange(0)
    return path[idx]


class EvalRecording:
    """The evaluator's view of a run on a Recorder; ``exps`` maps an experiment's name to its
    condition labels, ``methods`` the methods in the order of the report."""

    def __init__(self, rec: Recorder, exps: dict[str, list[str]], methods: tuple[str, ...]) -> None:
        self.rec, self.rr = rec, rec.rr
        rec.plan_frames, rec.plan_points = PLAN_FRAMES, PLAN_POINTS
        rec.plan_budget = PLAN_FRAMES * PLAN_POINTS
        self.exps, self.methods = exps, methods
        self.test = 0  # the test timeline
        self.sample = 0  # the sample timeline
        self.current: tuple[str, str] | None = None
        self.arms: dict[tuple[str, str], int] = {}
        self.drawn: dict[tuple[str, str], set] = {}  # the test goals drawn per (exp, condition)
        self.plans: dict[tuple[str, str], int] = {}
        self.styled: set[str] = set()
        # (exp, metric) -> (cond, method) -> values: the distributions, logged at close
        self.values: dict[tuple[str, str], dict[tuple[str, str], list[float]]] = {}
        self.babbled: set[str] = set()
        self.rec.rec.send_blueprint(blueprint(exps, methods))

    # -- static --------------------------------------------------------------------------------
    def scene(self, cfg: Any, n_starts: int) -> None:
        """The arc (chest frame, m), the start poses' hands and arms, a stick torso; static."""
        from reach.shared.babbling import babble, task
        rr, log = self.rr, self.rec.rec.log
        t = cfg.task
        arc = task.arc_points(cfg, np.linspace(t.arc_deg_min, t.arc_deg_max, 86))
        log("world/scene/arc", rr.LineStrips3D([arc.astype(np.float32)], colors=[(120, 120, 120, 255)],
                                                radii=[0.002]), static=True)
        q = babble.start_poses(cfg, n_starts)
        hands = kinematics.fk_hand(q)
        log("world/scene/starts", rr.Points3D(hands.astype(np.float32), colors=[(40, 220, 40, 255)], radii=0.008,
                                              labels=[f"start {i}" for i in range(len(q))]), static=True)
        log("world/scene/start_arms", rr.LineStrips3D(kinematics.joint_positions(q).astype(np.float32),
                                                      colors=[(40, 220, 40, 90)], radii=[0.004]), static=True)
        log("world/scene/torso", rr.LineStrips3D(np.array([[SHOULDER_R, SHOULDER_L], [(0, 0, 0), HEAD]],
                                                          np.float32), colors=[(200, 200, 200, 255)],
                                                 radii=[0.01]), static=True)

    def babble(self, name: str, ds: Any) -> None:
        """A dataset's hand paths (chest frame, m), one per episode on the ``babble`` timeline."""
        if name in self.babbled:
            return
        self.babbled.add(name)
        rr = self.rr
        strips = [ds.episode_hand(k)[::BABBLE_STRIDE].astype(np.float32) for k in range(ds.n_episodes)]
        colors = [(150, 150, 150, 120)] * len(strips)
        self.rec.rec.send_columns(f"world/babble/{part(name)}",
                                  indexes=[rr.TimeColumn("babble", sequence=np.arange(len(strips)))],
                                  columns=rr.LineStrips3D.columns(strips=strips, colors=colors).partition(
                                      [1] * len(strips)))

    # -- per test ------------------------------------------------------------------------------
    def reach(self, row: dict, arrays: dict) -> None:
        """One method's reach of one test goal (a result record and its arrays: ``_executed``
        (T, 3) m, ``_planned`` (T', 3) m, ``_q`` (T, 5) rad executed joints, ``_recorded`` a
        (planner, ReachPlan) with its beta trace)."""
        rr, rec = self.rr, self.rec
        exp, cond, m = row["experiment"], row["condition"], row["method"]
        key = (exp, cond)
        if key != self.current:
            if self.current is not None:  # the previous condition's test leaves the 3D view
                rec.time("test", self.test + 1)
                rec.rec.log(f"world/tests/{part(self.current[0])}/{part(self.current[1])}", rr.Clear(recursive=True))
            self.current = key
        if m == "planner":
            self.test += 1
        drawn_ids = self.drawn.setdefault(key, set())  # the condition's first DRAWN_TESTS test goals
        if row.get("test") not in drawn_ids and len(drawn_ids) < DRAWN_TESTS:
            drawn_ids.add(row.get("test"))
        if row.get("test") not in drawn_ids:  # counted in the distributions only
            self.metrics(row, drawn=False)
            return
        rec.time("test", self.test)
        base = f"world/tests/{part(exp)}/{part(cond)}"
        if m == self.methods[0] or m == "planner":
            rec.rec.log(f"{base}/target", rr.Points3D([np.asarray(row["goal"], np.float32)],
                                                      colors=[(255, 40, 40, 255)], radii=[0.01]))
        color = COLORS.get(m, (200, 200, 200, 255))
        drawn = m not in NO_PATHS
        if drawn and arrays.get("_executed") is not None:
            rec.path3d(f"{base}/{m}/executed", thin(arrays["_executed"]), color, 0.003)
        if drawn and arrays.get("_planned") is not None:
            rec.path3d(f"{base}/{m}/planned", thin(arrays["_planned"]), color[:3] + (110,), 0.002)
        if m == "planner" and arrays.get("_q") is not None and self.arms.get(key, 0) < ARM_TESTS:
            self.arms[key] = self.arms.get(key, 0) + 1
            self.arm(f"{base}/{m}/arm", np.asarray(arrays["_q"], np.float64), color)
        if arrays.get("_recorded") is not None and self.plans.get(key, 0) < RECORDED_PLANS:
            self.plans[key] = self.plans.get(key, 0) + 1
            planner, rp = arrays["_recorded"]
            self.map_neurons(planner.model)
            k = rec.plan(planner, rp, np.asarray(row["goal"]), arrays.get("_executed"))
            self.front(planner.model, rp, k)
            rec.rec.reset_time()  # the plan's timelines must not stick to the test rows that follow
            rec.time("test", self.test)
        self.metrics(row)

    def metrics(self, row: dict, drawn: bool = True) -> None:
        """A result record's distance (cm) and norm jerk, each as metric() takes it."""
        d, j = row.get("distance_m"), row.get("norm_jerk")
        for name, value in (("distance_cm", None if d is None else 100 * d), ("norm_jerk", j)):
            if value is not None:
                self.metric(row["experiment"], name, row["condition"], row["method"], value, drawn)

    def arm(self, entity: str, q: np.ndarray, color: tuple[int, ...]) -> None:
        """The arm's links (shoulder, upper arm, elbow, wrist, palm, hand: kinematics.joint_positions)
        at every row of q (T, 5) rad, on ``test`` (this test) and ``sample`` (counted across the run)."""
        rr = self.rr
        pts = kinematics.joint_positions(q).astype(np.float32)  # (T, 6, 3)
        n = len(pts)
        self.rec.rec.send_columns(entity, indexes=[rr.TimeColumn("test", sequence=np.full(n, self.test)),
                                                   rr.TimeColumn("sample", sequence=self.sample + np.arange(n))],
                                  columns=[*rr.LineStrips3D.columns(strips=list(pts)).partition([1] * n),
                                           *rr.LineStrips3D.columns(colors=[color] * n, radii=np.full(n, 0.008))])
        self.sample += n

    def front(self, model: Any, rp: Any, plan: int) -> None:
        """The spreading front of a default-mode plan: the neurons each wave activated (its beta
        trace), at their decoded hands (m), on ``plan`` / ``plan_step`` (the wave); at most
        PLAN_FRAMES waves, evenly spaced, PLAN_POINTS neurons each."""
        from reach.shared.learning.model import connected_rows
        result = getattr(rp, "result", None)
        trace = result.beta_trace if result is not None else []
        if not trace or str(rp.mode).startswith("faithful"):
            return
        picks = np.unique(np.linspace(0, len(trace) - 1, min(len(trace), PLAN_FRAMES)).round().astype(int))
        steps, strips = [], []
        for j in picks:
            rows, ok = connected_rows(model.connected, np.asarray(trace[j][1], np.int64))
            rows = rows[ok][:: max(1, int(ok.sum()) // PLAN_POINTS + 1)]
            if rows.size:
                steps.append(int(trace[j][0]))
                strips.append(np.asarray(model.hand[rows], np.float32))
        if not steps:
            return
        rr, n = self.rr, len(steps)
        self.rec.rec.send_columns(
            "world/map/front", indexes=[rr.TimeColumn("plan", sequence=np.full(n, plan)),
                                        rr.TimeColumn("plan_step", sequence=steps)],
            columns=[*rr.Points3D.columns(positions=np.concatenate(strips)).partition([len(x) for x in strips]),
                     *rr.Points3D.columns(colors=[(255, 255, 255, 255)] * n, radii=np.full(n, 0.004))])

    def close(self) -> None:
        """Close the recorder, then compact the file (a run logs thousands of small chunks; the
        viewer loads a compacted file much faster): ``rerun rrd optimize`` into a temporary file
        beside it, renamed over it; left as it is when that fails."""
        import os
        import subprocess
        import tempfile
        from reach.services.common.supervise import rerun_env
        from reach.services.common.viz import rerun_binary
        self.distributions()
        self.rec.close()
        path, exe = self.rec.path, rerun_binary()
        if path is None or exe is None or not Path(path).exists():
            return
        tmp = Path(path).with_name(Path(path).name + ".optimizing.rrd")
        try:
            with tempfile.TemporaryDirectory() as d:  # analytics off, no first-run banner
                subprocess.run([exe, "rrd", "optimize", str(path), "-o", str(tmp)],
                               env={**os.environ, **rerun_env(Path(d))}, timeout=600, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, check=True)
            os.replace(tmp, path)
        except (OSError, subprocess.SubprocessError) as e:
            log.warning("rerun rrd optimize %s: %s (the recording stays as written)", path, e)
            tmp.unlink(missing_ok=True)

    def map_neurons(self, model: Any) -> None:
        """A fixed subsample of the map's connected neurons at their decoded hands (m), grey; and,
        for a model that keeps it, the same neurons coloured by their body error (blue 0 to red
        BODY_ERROR_RED_M and beyond, shared/learning/body_error.py): where the map is unsure of
        the body, and an obstacle's grown clearance reaches further."""
        hand = np.asarray(model.hand, np.float32)
        idx = np.linspace(0, len(hand) - 1, min(MAP_NEURONS, len(hand))).astype(int)
        self.rec.rec.log("world/map/neurons", self.rr.Points3D(hand[idx], colors=[(160, 160, 160, 60)],
                                                               radii=0.0015))
        err = getattr(model, "body_error", None)
        if err is not None and len(hand):
            e = np.asarray(err, np.float64)[idx]
            self.rec.rec.log("world/map/body_error", self.rr.Points3D(
                hand[idx], colors=colormap(e / BODY_ERROR_RED_M), radii=0.0015), self.rr.AnyValues(body_error_m=e))

    def metric(self, exp: str, metric: str, cond: str, method: str, value: float, drawn: bool = True) -> None:
        """One test goal's value in its distribution, and when ``drawn`` as a point of the series
        ``cond method`` (a scatter over tests)."""
        rr = self.rr
        entity = f"metrics/{part(exp)}/{part(cond)}/{method}/{metric}"
        if drawn and entity not in self.styled:
            self.styled.add(entity)
            self.rec.rec.log(entity, rr.SeriesPoints(names=f"{cond} {method}", colors=[COLORS.get(method, (200,) * 4)],
                                                     marker_sizes=[2.0]), static=True)
        if drawn:
            self.rec.rec.log(entity, rr.Scalars(float(value)))
        self.values.setdefault((exp, metric), {}).setdefault((cond, method), []).append(float(value))

    def distributions(self) -> None:
        """Each metric's distribution per experiment / condition / method, static (it summarises
        the whole run, not a test goal): % of the test goals per log10 bin (histogram.py; bins
        shared by the experiment), a BarChart whose bars sit beside the other methods' in the
        same bin; and per experiment a markdown note with the bins and counts."""
        rr, log = self.rr, self.rec.rec.log
        for exp in self.exps:
            notes = [f"# {exp}: distributions", "",
                     "Bars: the share (%) of a condition's test goals in each bin, one bar per method, side by "
                     "side in this order (the colours of the scatters and the report's figures): "
                     + ", ".join(f"{m} {COLOR_NAMES.get(m, 'light grey')}" for m in self.methods)
                     + f". Bins: {histogram.BINS_PER_DECADE} per decade (values outside the range count in the "
                     "first or last bin).", ""]
            for metric, axis in HIST_AXES.items():
                cells = self.values.get((exp, metric), {})
                if not cells:
                    continue
                edges = histogram.log_edges(v for vals in cells.values() for v in vals)
                present = [m for m in self.methods if any(m == cm for _, cm in cells)]
                notes += [f"## {metric}: x = {axis}, from {edges[0]:.3g} to {edges[-1]:.3g}", "",
                          "| condition | " + " | ".join(present) + " |", "|---" * (len(present) + 1) + "|"]
                for cond in self.exps[exp]:
                    counts = []
                    for j, m in enumerate(present):
                        pct, n = histogram.shares(cells.get((cond, m), []), edges)
                        counts.append(str(n))
                        if n == 0:
                            continue
                        x, w = histogram.grouped_bars(edges, j, len(present))
                        log(f"metrics/{part(exp)}/{part(cond)}/{m}/{metric}_hist",
                            rr.BarChart(pct.astype(np.float32), abscissa=x, widths=w.astype(np.float32),
                                        color=COLORS.get(m, (200, 200, 200, 255))), static=True)
                    notes.append(f"| {cond} | " + " | ".join(counts) + " |")
                notes.append("")
            log(f"metrics/{part(exp)}/histograms", rr.TextDocument("\n".join(notes), media_type="text/markdown"),
                static=True)


def blueprint(exps: dict[str, list[str]], methods: tuple[str, ...]) -> Any:
    """The layout: the current test in 3D beside the map activity and the babbling (tabs), the
    metrics of each experiment below (tabs: the distance distribution, a bar chart per condition;
    the scatters of distance and jerk per test goal side by side, a series per condition and
    method; the jerk distribution)."""
    import rerun.blueprint as rrb
    scene = "+ /world/scene/**"
    test_view = rrb.Spatial3DView(name="test: arm, target, hand paths", origin="/world",
                                  contents=["+ /world/tests/**", scene])
    map_view = rrb.Spatial3DView(name="map activity (beta) of a plan", origin="/world",
                                 contents=["+ /world/map/**", "+ /world/goal/**", "+ /world/target",
                                           "+ /world/hand/**", scene])
    babble_view = rrb.Spatial3DView(
        name="babbling", origin="/world", contents=["+ /world/babble/**", scene],
        time_ranges=[rrb.VisibleTimeRange("babble", start=rrb.TimeRangeBoundary.infinite(),
                                          end=rrb.TimeRangeBoundary.cursor_relative(seq=0))])

    def series(exp: str, metric: str) -> list[str]:
        return [f"+ /metrics/{part(exp)}/{part(c)}/{m}/{metric}" for c in exps[exp] for m in methods]

    def hist_tab(exp: str, metric: str) -> Any:  # a bar chart per condition, the bins' note beside
        views = [rrb.BarChartView(name=f"{exp} {c}: % of goals per {HIST_AXES[metric]} bin",
                                  origin=f"/metrics/{part(exp)}/{part(c)}",
                                  contents=[f"+ /metrics/{part(exp)}/{part(c)}/{m}/{metric}_hist" for m in methods],
                                  # its legend lists whole entity paths over the bars: the note names the colours
                                  plot_legend=rrb.PlotLegend(visible=False))
                 for c in exps[exp]]
        note = rrb.TextDocumentView(name=f"{exp}: bins", origin=f"/metrics/{part(exp)}/histograms")
        return rrb.Horizontal(*views, note, column_shares=[2] * len(views) + [1],
                              name=f"{exp}: {metric.split('_')[0]} distribution")

    metric_tabs = []
    for exp in exps:  # the distance distribution first: it is what a researcher reads a run by
        metric_tabs += [hist_tab(exp, "distance_cm"),
                        rrb.Horizontal(*[rrb.TimeSeriesView(name=f"{exp}: {label} per test goal",
                                                            origin=f"/metrics/{part(exp)}",
                                                            contents=series(exp, metric))
                                         for metric, label in METRIC_UNITS.items()], name=f"{exp}: per test goal"),
                        hist_tab(exp, "norm_jerk")]
    return rrb.Blueprint(
        rrb.Vertical(rrb.Horizontal(test_view, rrb.Tabs(map_view, babble_view)),
                     rrb.Tabs(*metric_tabs) if metric_tabs else rrb.TextDocumentView(origin="/notes"),
                     row_shares=[3, 2]),
        # paused: a file the viewer opens plays from its first test on, and at 30 tests a second
        # a researcher would chase it (and the web viewer's load never settles while it plays)
        rrb.TimePanel(timeline="test", play_state="paused"), collapse_panels=False)
