"""Every parameter of reach in one place: dataclasses with defaults, TOML loading, CLI overrides.

Sections follow the services and the paper:
- ``robot``:  the MuJoCo arm (physics step, actuator gains).
- ``task``:   the babbling geometry (paper Fig. 6b): the arc, the start poses, timing.
- ``babble``: the babbling curriculum and the oracle's random variation.
- ``ae``:     pass 1, the autoencoder (paper IV-A, Table I).
- ``map``:    pass 2, the neural map (eq. 4, eq. 5, medRes).
- ``bundle``: pass 3, trajectory bundles (eq. 1, Alg. 1): phi, lnr/fix/par, eta_D, tau_D.
- ``plan``:   planning (eq. 3, Alg. 2): eta_B, tau_B, lambda, max_step, mode.
- ``eval``:   the evaluator (section VI).
- ``zenoh``, ``paths``: deployment.

Units: metres, radians, seconds unless a name says otherwise (``*_deg``).
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

from reach.shared.errors import BadRequest


@dataclass
class ZenohConf:
    """Loopback by default: one router listens, every service connects (no multicast)."""

    router: str = "tcp/127.0.0.1:7447"
    # -1: a client started before the router waits and retries instead of failing.
    connect_timeout_ms: int = -1
    # Short lease so a hung service is noticed within ~2 s (STACK-NOTES).
    lease_ms: int = 2000
    query_timeout_s: float = 30.0


@dataclass
class RobotConf:
    """MuJoCo body of the Meka-A2-like left arm (shared/body/robot.py builds the MJCF)."""

    # physics step, s: 5 ms with implicitfast stays within 1.1 mrad of a 0.5 ms reference and
    # runs ~2x faster than 2 ms (benchmarks/bench_sim.py); tracking error itself is ~3 mrad.
    timestep: float = 0.005
    control_substeps: int = 2  # physics steps per control update (10 ms control)
    # Position gain (Nm/rad) and velocity gain (Nm s/rad) per actuated joint J0..J4.
    kp: tuple[float, ...] = (400.0, 400.0, 200.0, 200.0, 40.0)
    kv: tuple[float, ...] = (40.0, 40.0, 20.0, 20.0, 4.0)
    wrist_kp: float = 40.0
    settle_s: float = 0.5  # hold of the last command after an execute, before the final state


@dataclass
class TaskConf:
    """The babbling arc in the chest (robot) frame: x forward, y left, z up.

    Goals lie on a horizontal circular arc of ``arc_radius`` around ``arc_centre``, at angles
    ``arc_deg_min``..``arc_deg_max`` measured from +x towards +y (the robot's left).
    """

    arc_centre: tuple[float, float, float] = (0.0, 0.185, 0.084)
    arc_radius: float = 0.50
    arc_deg_min: float = -40.0
    arc_deg_max: float = 45.0
    # The one fixed start (outstretched arm on the arc) and the eight starts (on the arc).
    fixed_start_deg: float = 45.0
    n_starts: int = 8
    dt: float = 0.05  # sampling interval of motor-sensory trajectories, s (20 Hz)
    min_duration_s: float = 2.0  # a reach lasts at least this; longer if velocity limits ask
    on_arc_tol_m: float = 0.01  # a trajectory "starts and ends on the arc" within this


@dataclass
class BabbleConf:
    episodes: int = 700
    starts: int = 1  # 1: the fixed start; 8: the eight starts
    seed: int = 1  # the training babbling
    # Seeds of the goal sets (issue 10, defect 3): every parameter is chosen on the validation
    # goals, the results are reported on the test goals, never looked at while choosing. The plan
    # defaults were chosen on goals of seed 1001, so 1001 is the validation seed and the test
    # seed is a fresh one.
    test_seed: int = 3001
    validation_seed: int = 1001  # used for nothing but choosing parameters
    via_points: int = 1  # random intermediate joint-space via points per episode
    via_sigma: float = 0.25  # rad, spread of the random via-point offsets
    test_goals_one_start: int = 300
    test_goals_per_start: int = 150
    retries: int = 5


@dataclass
class AutoencoderConf:
    """Pass 1 (paper IV-A): tanh deep autoencoder A -> A' -> A."""

    latent_dim: int = 6  # |A'|
    hidden: tuple[int, ...] = (64, 32)
    epochs: int = 400
    batch_size: int = 512
    lr: float = 0.02  # one-cycle peak learning rate (Adam); the paper's 0.1 x 1e6 is historical
    max_updates: int = 3000  # optimiser-step budget (one-cycle converges on steps, not epochs)
    patience: int = 40  # early stopping on the validation split, in epochs
    val_fraction: float = 0.1
    test_fraction: float = 0.1
    seed: int = 0
    threads: int = 1  # torch threads; 1 on this 2-core machine (STACK-NOTES)


@dataclass
class MapConf:
    """Pass 2 (paper V-B, eq. 4 and 5)."""

    resolution: str = "medRes"  # the Resolution function of eq. 5
    resolution_factor: float = 1.0  # 1, 2, 3: medRes, 2x medRes, 3x medRes
    neighbours: int = 1  # +-cells on each axis added around every babbled point
    ball_margin: float = 0.95  # scaled centres lie within this radius of the unit ball


@dataclass
class BundleConf:
    """Pass 3 (paper V-C, eq. 1, Alg. 1)."""

    phi: int = 3  # bundle width: top-phi firing neurons per point
    variant: str = "lnr"  # lnr | fix | par
    eta_D: float = 1.0  # eq. 1 learning rate per co-activation (1.0: fix gives exactly 1.0)
    tau_D: float = 1.0e6  # eq. 1 decay time constant, seconds of babbling time
    online: bool = True  # learner: update B from babbling episodes announced on Zenoh
    online_batch: int = 25  # episodes per online update (and new model version)


@dataclass
class PlanConf:
    """Planning (paper V-D, eq. 3, Alg. 2). Paper values: eta_B 0.1, tau_B 1e3, lambda 1e3, 80."""

    mode: str = "default"  # default | faithful | faithful-group
    eta_B: float = 0.1
    tau_B: float = 1.0e3
    lam: float = 1.0e3  # lambda of chi = lambda beta + F[r, n]
    max_step: int = 80
    spread_per_step: int = 1  # eq. 3 updates per planning step (faithful mode)
    # Image of completion for a Cartesian target: the connected neurons whose decoded hand lies
    # within goal_radius (widened to 1.5 x the nearest one's distance when that is larger);
    # a target farther than reach_tolerance from every learned hand position is unreachable.
    # 1 cm / 16 waves: median 0.74 cm vs 1.16 cm at 2 cm / 3 waves (80 eight-start test goals).
    goal_radius: float = 0.01  # m
    goal_seed_waves: int = 16  # default mode: latency spread of the graded goal group
    reach_tolerance: float = 0.03  # m
    start_group: int = 16  # default mode: start image, the nearest movers in joint positions
    start_fallback: int = 64  # no path from those: the nearest reachable of start_group x this
    max_waves: int = 400  # default mode: cap on spreading waves
    smooth: bool = True  # default mode: smooth the decoded joint path before execution
    smooth_sigma: float = 2.0  # neurons, Gaussian smoothing width (default mode)


@dataclass
class ClosedLoopConf:
    """The closed loop's tunables (shared/planning/closed_loop.py ClosedLoopReacher; the figures
    behind them are in docs/measurements/planning.md)."""

    confirm_tol: float = 0.05  # rad: the sensed joints confirm a neuron's prediction within this
    track_tol: float = 0.05  # rad: the arm tracks the last command within this (+ its step)
    max_approach: int = 10  # steps a commanded neuron is approached before relocalising
    readout: Literal["latent", "sensed"] = "sensed"  # the sensed state read by positions or in A'
    readout_k: int = 16  # active neurons in the sensed state's image
    readout_radius: float | None = 0.05  # of the nearest, in the read-out's units (None: all k)
    cover: float = 0.15  # the goal's activity does not cover the arm beyond this gap
    uncovered: Literal["reenter", "stop", "take"] = "reenter"  # what to do then
    max_reentry: int = 40  # steps a re-entry neuron is approached
    release_steps: int = 3  # a removed goal's activity is gone after this many steps
    step_vel: float = 1.8  # x the velocity limits: the most one step may ask for (the sim refuses 2x)


@dataclass
class EvalConf:
    quick: bool = False
    success_cm: tuple[float, ...] = (1.0, 2.0, 5.0)
    off_arc_offsets: tuple[float, ...] = (0.03, -0.03)  # E6: m above/below, inside/outside
    seed: int = 7
    # LWLR inverse-model baseline (shared/evaluation/inverse_models.py): k nearest babbled
    # samples, Gaussian width in m
    lwlr_k: int = 32
    lwlr_bandwidth: float = 0.01
    lwlr_choose: bool = True  # choose lwlr_k / lwlr_bandwidth per model on the validation goals
    validation_goals: int = 100  # goals of the validation set (babble.validation_seed)


@dataclass
class PathsConf:
    home: str = "var"  # run folder for data, models, logs, supervisord sockets (repo-relative)


@dataclass
class Config:
    zenoh: ZenohConf = field(default_factory=ZenohConf)
    robot: RobotConf = field(default_factory=RobotConf)
    task: TaskConf = field(default_factory=TaskConf)
    babble: BabbleConf = field(default_factory=BabbleConf)
    ae: AutoencoderConf = field(default_factory=AutoencoderConf)
    map: MapConf = field(default_factory=MapConf)
    bundle: BundleConf = field(default_factory=BundleConf)
    plan: PlanConf = field(default_factory=PlanConf)
    loop: ClosedLoopConf = field(default_factory=ClosedLoopConf)
    eval: EvalConf = field(default_factory=EvalConf)
    paths: PathsConf = field(default_factory=PathsConf)


class ConfigError(BadRequest):
    """A configuration key or value that does not fit the schema."""


def _coerce(value: Any, like: Any, where: str) -> Any:
    """Convert ``value`` to the type of the default ``like``; raise ConfigError naming ``where``."""
    if isinstance(like, bool):
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0"):
            return value.lower() in ("true", "1")
        raise ConfigError(f"{where}: expected a bool, got {value!r}")
    if isinstance(like, int):
        try:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: expected an integer, got {value!r}") from None
    if isinstance(like, float):
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: expected a number, got {value!r}") from None
    if isinstance(like, tuple):
        if isinstance(value, str):
            value = json.loads(value) if value.strip().startswith("[") else value.split(",")
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        item = like[0] if like else 0.0
        return tuple(_coerce(v, item, f"{where}[{i}]") for i, v in enumerate(value))
    if isinstance(like, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def merge(cfg: Config, data: dict[str, Any], source: str = "config") -> Config:
    """Return a copy of ``cfg`` with the nested ``data`` (section -> key -> value) applied."""
    out = dataclasses.replace(cfg)
    for section, values in data.items():
        if section not in {f.name for f in fields(Config)}:
            raise ConfigError(f"{source}: unknown section {section!r}")
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: section {section!r} must be a table")
        sub = getattr(out, section)
        names = {f.name for f in fields(sub)}
        changes = {}
        for key, value in values.items():
            if key not in names:
                raise ConfigError(f"{source}: unknown key {section}.{key}")
            changes[key] = _coerce(value, getattr(sub, key), f"{section}.{key}")
        setattr(out, section, dataclasses.replace(sub, **changes))
    validate(out)
    return out


def override(cfg: Config, assignments: list[str]) -> Config:
    """Apply CLI overrides like ``["plan.eta_B=0.2", "bundle.variant=fix"]``."""
    data: dict[str, dict[str, Any]] = {}
    for a in assignments:
        if "=" not in a or "." not in a.split("=", 1)[0]:
            raise ConfigError(f"override {a!r}: expected section.key=value")
        key, value = a.split("=", 1)
        section, name = key.split(".", 1)
        data.setdefault(section, {})[name] = value
    return merge(cfg, data, "override")


def load(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Defaults, then the TOML file at ``path`` (if any), then ``overrides``."""
    cfg = Config()
    if path is not None:
        with open(path, "rb") as f:
            cfg = merge(cfg, tomllib.load(f), str(path))
    if overrides:
        cfg = override(cfg, overrides)
    validate(cfg)
    return cfg


def validate(cfg: Config) -> None:
    """Raise ConfigError on values that cannot work."""
    if cfg.bundle.variant not in ("lnr", "fix", "par"):
        raise ConfigError(f"bundle.variant: unknown variant {cfg.bundle.variant!r} (lnr|fix|par)")
    if cfg.plan.mode not in ("default", "faithful", "faithful-group"):
        raise ConfigError(f"plan.mode: unknown mode {cfg.plan.mode!r} (default|faithful|faithful-group)")
    if not 2 <= cfg.ae.latent_dim <= 10:
        raise ConfigError("ae.latent_dim: |A'| must lie in 2..10")
    if cfg.bundle.phi < 1:
        raise ConfigError("bundle.phi: must be >= 1")
    if cfg.map.resolution != "medRes":
        raise ConfigError(f"map.resolution: unknown Resolution function {cfg.map.resolution!r}")
    if cfg.map.resolution_factor <= 0:
        raise ConfigError("map.resolution_factor: must be > 0")
    if len(cfg.robot.kp) != 5 or len(cfg.robot.kv) != 5:
        raise ConfigError("robot.kp/kv: need 5 gains (J0..J4)")
    if len({cfg.babble.seed, cfg.babble.test_seed, cfg.babble.validation_seed}) != 3:
        raise ConfigError("babble.seed, babble.test_seed and babble.validation_seed must differ "
                          "(training, testing and choosing parameters use separate goals)")
    if cfg.babble.starts not in (1, cfg.task.n_starts):
        raise ConfigError(f"babble.starts: 1 or {cfg.task.n_starts}")
    if cfg.task.dt <= 0 or cfg.robot.timestep <= 0:
        raise ConfigError("task.dt and robot.timestep must be > 0")


def to_dict(cfg: Config) -> dict[str, Any]:
    """Plain nested dict (tuples as lists), JSON- and msgpack-ready."""

    def conv(v: Any) -> Any:
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return conv(dataclasses.asdict(cfg))


def from_dict(data: dict[str, Any]) -> Config:
    return merge(Config(), data, "dict")


def to_toml(cfg: Config) -> str:
    """The whole configuration as TOML text (loadable by :func:`load`)."""

    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        raise TypeError(v)

    lines = []
    for section, values in to_dict(cfg).items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {val(v)}" for k, v in values.items()]
        lines.append("")
    return "\n".join(lines)
