"""The evaluator's figures, like the paper's Fig. 7 (matplotlib, Agg; written as PNG).

- ``<exp>_box.png`` (like Fig. 7a/b): box plots of norm jerk and distance per condition, the
  methods side by side;
- ``<exp>_vs_y.png`` (like Fig. 7c/d): binned median and quartiles of both against the goal's y,
  one line per condition, for one method (the planner).

``by`` maps (condition, method) to that cell's result records (shared/evaluation/tables.py).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from reach.shared.evaluation.tables import column  # noqa: E402
from reach.shared.evaluation.trends import METRICS  # noqa: E402

# the experiments' variables in words (x labels, report text)
VARIABLE_LABELS = {"test_set": "test set", "train_size": "training trajectories (babbled reaches)",
                   "ae.latent_dim": "|A'| (latent dimensions)", "bundle.phi": "bundle width φ",
                   "map.resolution_factor": "map resolution (× medRes)", "bundle.variant": "bundle formation",
                   "bundle.eta_D": "eta_D (eq. 1 learning rate)", "scene": "obstacle scene"}


def variable_label(variable: str) -> str:
    """An experiment's variable in words ("test set" for test_set), else the variable itself."""
    return VARIABLE_LABELS.get(variable, variable)


COLORS = {"planner": "tab:blue", "faithful": "tab:orange", "oracle": "tab:green", "replay": "tab:red",
          "rrtconnect": "tab:gray", "faithful-group": "tab:olive", "nn": "tab:purple", "lwlr": "tab:brown",
          "corrected": "tab:cyan", "weighted": "tab:pink", "planner-arm": "navy"}
N_BINS = 8  # goal-y bins of the *_vs_y figures
LOG_RATIO = 20.0  # box plots go to a log axis when p95/p5 of the positive values exceeds this


def _box_panel(ax, conds, methods, data, ylabel, title):
    """Box plots of ``data`` ((condition, method) -> values) on ``ax``; a symmetric log axis when the
    positive values span more than LOG_RATIO (p95 / p5): linear from 0 up to the smallest positive
    value's decade, logarithmic above, so zeros sit at 0 as themselves (never clipped to a floor
    that would look like data). The number of zeros is written under each box that has any.
    Returns whether the axis is symlog."""
    m = len(methods)
    w = 0.8 / max(m, 1)
    allpos = np.concatenate([v[v > 0] for v in data.values() if v.size] or [np.array([])])
    log = allpos.size > 1 and np.percentile(allpos, 95) / max(np.percentile(allpos, 5), 1e-300) > LOG_RATIO
    linthresh = 10.0 ** np.floor(np.log10(float(allpos.min()))) if allpos.size else 1e-6
    zeros = []
    for j, meth in enumerate(methods):
        vals, pos = [], []
        for i, c in enumerate(conds):
            v = data.get((c, meth), np.array([]))
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            vals.append(v)
            pos.append(i + (j - (m - 1) / 2) * w)
            if log and (nz := int(np.sum(v <= 0))):
                zeros.append((pos[-1], nz, v.size, meth))
        if not vals:
            continue
        bp = ax.boxplot(vals, positions=pos, widths=w * 0.85, patch_artist=True, manage_ticks=False,
                        flierprops=dict(marker=".", markersize=3, alpha=0.5,
                                        markeredgecolor=COLORS.get(meth, "grey")),
                        medianprops=dict(color="black", linewidth=1.2))
        for b in bp["boxes"]:
            b.set_facecolor(COLORS.get(meth, "grey"))
            b.set_alpha(0.75)
    ax.set_xticks(range(len(conds)))
    ax.set_xticklabels(conds, rotation=0 if len(conds) < 6 else 30)
    ax.set_xlim(-0.6, len(conds) - 0.4)
    if log:
        ax.set_yscale("symlog", linthresh=linthresh, linscale=0.5)
        ax.set_ylim(bottom=0)
        ylabel += f" (symlog: linear below {linthresh:.0e})"
        for x, nz, n, meth in zeros:
            ax.annotate(f"{nz}/{n}\n= 0", (x, 0), xytext=(0, 3), textcoords="offset points", ha="center",
                        va="bottom", fontsize=6.5, color=COLORS.get(meth, "grey"))
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3, which="both" if log else "major")
    return log


def box(path: Path, exp: str, title: str, variable: str, conds: list[str], methods: list[str],
        by: dict) -> dict:
    """Write the box-plot figure to ``path``; return {"jerk": log axis?, "distance": log axis?}."""
    panel_w = 1.5 + 0.45 * len(conds) * max(len(methods), 1)
    if panel_w <= 7.0:  # side by side like the paper; stacked when the panels would be too wide
        fig, axes = plt.subplots(1, 2, figsize=(max(10.0, 2 * panel_w), 4.8), layout="constrained")
    else:
        fig, axes = plt.subplots(2, 1, figsize=(min(panel_w, 14.0), 8.6), layout="constrained")
    logs = {}
    for ax, (metric, letter) in zip(axes, (("jerk", "a"), ("distance", "b"))):
        key, scale, unit, label = METRICS[metric]
        data = {(c, m): column(by.get((c, m), []), key, scale) for c in conds for m in methods}
        ylabel = "norm jerk, executed (unitless)" if metric == "jerk" else f"distance ({unit})"
        logs[metric] = _box_panel(ax, conds, methods, data, ylabel, f"({letter}) {label.capitalize()}")
        ax.set_xlabel(variable_label(variable))
    handles = [Patch(facecolor=COLORS.get(m, "grey"), alpha=0.75, label=m) for m in methods]
    fig.suptitle(f"{exp}: {title}")
    fig.legend(handles=handles, loc="outside lower center", ncol=len(methods), frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return logs


def _goal_y(row: dict) -> float:
    g = row.get("goal")
    if g is None:
        return float("nan")
    g = np.asarray(g, dtype=float).ravel()
    return float(g[1]) if g.size >= 2 else float("nan")


def vs_y(path: Path, exp: str, title: str, conds: list[str], method: str, by: dict) -> None:
    """Write the against-goal-y figure of ``method`` to ``path`` (N_BINS equal bins of goal y, m)."""
    ys = {c: np.array([_goal_y(r) for r in by.get((c, method), [])], dtype=float) for c in conds}
    ally = np.concatenate([y[np.isfinite(y)] for y in ys.values()] or [np.array([])])
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4))
    if ally.size:
        lo, hi = float(ally.min()), float(ally.max())
        if hi - lo < 1e-9:
            lo, hi = lo - 0.005, hi + 0.005
        edges = np.linspace(lo, hi, N_BINS + 1)
        centres = 0.5 * (edges[1:] + edges[:-1])
        width = edges[1] - edges[0]
        k = len(conds)
        for ax, (metric, letter) in zip(axes, (("jerk", "c"), ("distance", "d"))):
            key, scale, unit, label = METRICS[metric]
            for i, c in enumerate(conds):
                rows = by.get((c, method), [])
                if not rows:
                    continue
                v, y = column(rows, key, scale), ys[c]
                ok = np.isfinite(v) & np.isfinite(y)
                idx = np.clip(np.digitize(y[ok], edges) - 1, 0, N_BINS - 1)
                # median and quartiles per bin (never below 0 as a mean - std would go); no bar
                # for a bin holding a single goal
                q = np.full((3, N_BINS), np.nan)
                for b in range(N_BINS):
                    vb = v[ok][idx == b]
                    if vb.size:
                        q[:, b] = np.percentile(vb, [25, 50, 75]) if vb.size > 1 else [vb[0]] * 3
                off = (i - (k - 1) / 2) * width * 0.6 / max(k, 1)
                ax.errorbar(centres + off, q[1], yerr=np.vstack([q[1] - q[0], q[2] - q[1]]), marker="o",
                            markersize=4, capsize=3, linewidth=1.3, label=c)
            u = f" ({unit})" if unit else " (normalised, unit step)"
            ax.set_xlabel("goal y (m, chest frame, + = robot's left)")
            ax.set_ylabel(f"{label}{u}: median, quartiles")
            ax.set_title(f"({letter}) {label.capitalize()} vs goal y, {method}")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, title="condition", title_fontsize=8, loc="best", framealpha=0.6)
    else:
        for ax in axes:
            ax.text(0.5, 0.5, f"no {method} results", ha="center", va="center", transform=ax.transAxes)
    fig.suptitle(f"{exp}: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


GROWTH_COLORS = {"decay": "tab:blue", "no-decay": "tab:red", "short-decay": "tab:green"}
GROWTH_MARKERS = {"decay": ("s", 9), "no-decay": ("o", 5), "short-decay": ("^", 6)}  # lines that coincide stay visible


def growth_curve(path: Path, exp: str, title: str, table: list[dict], before: str = "before growth") -> None:
    """E10: (a) median end distance (cm, 95 % bootstrap interval) and mean, (b) reached fraction,
    against the episodes babbled since the forearm grew (conditions "N episodes"), one line per
    arm; each arm's value before growth as a dotted horizontal line. ``table``: report cells."""
    arms = list(dict.fromkeys(c["method"] for c in table))
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.4), layout="constrained")
    for arm in arms:
        col = GROWTH_COLORS.get(arm, "grey")
        cells = sorted(((int(c["condition"].split()[0]), c) for c in table
                        if c["method"] == arm and c["condition"] != before), key=lambda x: x[0])
        ref = [c for c in table if c["method"] == arm and c["condition"] == before]
        x = np.array([n for n, _ in cells], float)
        med = np.array([c["distance_cm"]["median"] for _, c in cells], float)
        ci = np.array([c["distance_cm"].get("median_ci") or [np.nan, np.nan] for _, c in cells], float)
        mk, ms = GROWTH_MARKERS.get(arm, ("o", 5))
        axes[0].errorbar(x, med, yerr=np.abs(np.vstack([med - ci[:, 0], ci[:, 1] - med])), marker=mk, markersize=ms,
                         capsize=3, color=col, label=f"{arm}, median")
        axes[0].plot(x, [c["distance_cm"]["mean"] for _, c in cells], "--", color=col, alpha=0.6,
                     label=f"{arm}, mean")
        axes[1].plot(x, [100 * (c.get("reached") or 0.0) for _, c in cells], marker=mk, markersize=ms, color=col,
                     label=arm)
        if ref:
            axes[0].axhline(ref[0]["distance_cm"]["median"], color=col, linestyle=":", alpha=0.8,
                            label=f"{arm}, median before growth")
            axes[1].axhline(100 * (ref[0].get("reached") or 0.0), color=col, linestyle=":", alpha=0.8)
    for ax, ylabel, letter in ((axes[0], "end distance (cm)", "a"), (axes[1], "plans that reached (%)", "b")):
        ax.set_xscale("symlog", linthresh=50)
        ax.set_xlim(-3, 1.3 * max([int(c["condition"].split()[0]) for c in table if c["condition"] != before] or [1]))
        ax.set_xlabel("episodes babbled since the forearm grew 10 % (symlog)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"({letter}) {ylabel}, dotted: before growth")
        ax.grid(alpha=0.3)
    axes[0].set_ylim(bottom=0)
    axes[0].legend(fontsize=7, loc="best", framealpha=0.6)
    fig.suptitle(f"{exp}: {title}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
