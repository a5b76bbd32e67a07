"""Every parameter of reach in one place: dataclasses with defaults, TOML loading, CLI overrides.

Sections follow the services and the paper:
- ``robot``:  the MuJoCo arm (physics step, actuator gains); ``task``: the babbling geometry (paper
  Fig. 6b): the arc, the start poses, timing.
- ``babble``: the babbling curriculum and the oracle's random variation.
- ``ae``:     pass 1, the autoencoder (paper IV-A, Table I).
- ``map``:    pass 2, the neural map (eq. 4, eq. 5, medRes).
- ``bundle``: pass 3, trajectory bundles (eq. 1, Alg. 1): phi, lnr/fix/par, eta_D, tau_D.
- ``plan``:   planning (eq. 3, Alg. 2): eta_B, tau_B, lambda, max_step, mode.
- ``eval``:   the evaluator (section VI); ``zenoh``, ``paths``: deployment.
Units: metres, radians, seconds unless a name says otherwise (``*_deg``).

Every field carries its own schema, and everything else is derived from it: an enumeration is a
``Literal[...]`` type (its values are the only ones allowed), bounds and units sit in the field's metadata,
written ``field(default=6, metadata=bound(2, 10))`` (closed interval; ``lo_open=True`` excludes ``lo``;
``unit=`` names the unit where a comment would; ``label=`` is the word or symbol an error message uses).
:func:`validate` checks every field against its :func:`specs` (plus the cross-field rules it lists),
:func:`choices` gives the CLI its choices, and ``reach.shared.wire.codec.schema_of`` turns a section
into a wire schema (the planner's ``params``); the schema's machinery is shared/config_schema.py.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

from reach.shared.config_schema import ConfigError, Spec, bound, choices, meta, specs  # noqa: F401 - re-exported


@dataclass
class ZenohConf:
    """Loopback by default: one router listens, every service connects (no multicast)."""

    router: str = "tcp/127.0.0.1:7447"
    connect_timeout_ms: int = -1  # a client started before the router waits and retries
    # Short lease so a hung service is noticed within ~2 s (zenoh's default lease takes ~8 s).
    lease_ms: int = 2000
    query_timeout_s: float = 30.0
    # A folder made by `python -m reach.services.common.secure DIR`: TLS, a password per service,
    # access control on the router (use a tls/ router endpoint); "" = the plain loopback deployment.
    secure_dir: str = ""
    # Queries waiting for a service's workers, at most: past it a query is answered `busy` at
    # once with retry_after_s = busy_retry_s (a flood must not grow memory without bound).
    queue_max: int = field(default=64, metadata=bound(1, unit="queries"))
    # Subscriber messages are never answered busy: their own queue drops the oldest past this
    # (large: the learner's online updates take every babbled episode, bursts included).
    sub_queue_max: int = field(default=4096, metadata=bound(1, unit="messages"))
    busy_retry_s: float = field(default=0.5, metadata=bound(0, lo_open=True, unit="s"))
    # A request payload larger than this is refused (bad_request) before it is decoded; the
    # largest legitimate one (a 60 s execute, 1200 x 10 float64) is about 100 kB.
    max_request_bytes: int = field(default=8 * 2**20, metadata=bound(64, unit="bytes"))


@dataclass
class RobotConf:
    """MuJoCo body of the Meka-A2-like left arm (shared/body/robot.py builds the MJCF)."""

    # physics step, s: 5 ms with implicitfast stays within 1.1 mrad of a 0.5 ms reference and
    # runs ~2x faster than 2 ms (benchmarks/bench_sim.py); tracking error itself is ~3 mrad.
    timestep: float = field(default=0.005, metadata=bound(0, lo_open=True, unit="s"))
    control_substeps: int = 2  # physics steps per control update (10 ms control)
    kp: tuple[float, ...] = (400.0, 400.0, 200.0, 200.0, 40.0)  # position gain per joint J0..J4, Nm/rad
    kv: tuple[float, ...] = (40.0, 40.0, 20.0, 20.0, 4.0)  # velocity gain, Nm s/rad
    wrist_kp: float = 40.0
    settle_s: float = 0.5  # hold of the last command after an execute, before the final state
    forearm_scale: float = field(default=1.0, metadata=bound(0.5, 1.5, unit="x"))  # forearm (J3-J4, 0.27747 m) x the Meka's: E10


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
    dt: float = field(default=0.05, metadata=bound(0, lo_open=True, unit="s"))  # sampling interval of trajectories (20 Hz)
    min_duration_s: float = 2.0  # a reach lasts at least this; longer if velocity limits ask
    on_arc_tol_m: float = 0.01  # a trajectory "starts and ends on the arc" within this


@dataclass
class BabbleConf:
    episodes: int = 700
    starts: int = 1  # 1: the fixed start; 8: the eight starts
    seed: int = 1  # the training babbling
    test_seed: int = 3001  # goal sets (issue 10): parameters chosen on validation goals (1001), results on test (3001)
    validation_seed: int = 1001  # used for nothing but choosing parameters
    via_points: int = 1  # random intermediate joint-space via points per episode
    via_sigma: float = 0.25  # rad, spread of the random via-point offsets
    test_goals_one_start: int = 300
    test_goals_per_start: int = 150
    retries: int = 5
    # how the training episodes start (shared/babbling/strategies.py); chained: chain_length episodes per chain
    strategy: Literal["paper", "chained", "random-start", "curious"] = field(default="paper", metadata=meta(label="strategy"))
    chain_length: int = field(default=20, metadata=bound(1, 10000, unit="episodes"))
    curious_batch: int = field(default=400, metadata=bound(1, 100000, unit="episodes"))  # curious: between two relearnings


@dataclass
class AutoencoderConf:
    """Pass 1 (paper IV-A): tanh deep autoencoder A -> A' -> A."""

    latent_dim: int = field(default=6, metadata=bound(2, 10, label="|A'|"))  # |A'|
    hidden: tuple[int, ...] = (64, 32)
    epochs: int = 400
    batch_size: int = 512
    lr: float = 0.02  # one-cycle peak learning rate (Adam); the paper's 0.1 x 1e6 is historical
    max_updates: int = 3000  # optimiser-step budget (one-cycle converges on steps, not epochs)
    patience: int = 40  # early stopping on the validation split, in epochs
    val_fraction: float = 0.1
    test_fraction: float = 0.1
    seed: int = 0
    threads: int = 1  # torch threads; 1 on a 2-core machine (with a sim busy on the other core, 2 threads ran 2x slower)
    # what of the camera's view joins a(t): the hand (the paper), or hand, elbow and wrist (shared/body/features.py)
    vision: Literal["hand", "arm"] = field(default="hand", metadata=meta(label="vision"))
    # what the model keeps as each neuron's predicted body besides the decoder's: "forward" also learns
    # joints -> the seen body from the babbled samples (shared/learning/forward_model.py) and keeps it
    # at each neuron's decoded joints (Model.forward_body; planned on with plan.body_source = forward)
    body_model: Literal["decoder", "forward"] = field(default="decoder", metadata=meta(label="body model"))
    forward_hidden: int = field(default=128, metadata=bound(4, 4096))  # the forward model's two tanh layers
    forward_updates: int = field(default=10000, metadata=bound(1, 10_000_000))  # its Adam steps


@dataclass
class MapConf:
    """Pass 2 (paper V-B, eq. 4 and 5)."""

    resolution: Literal["medRes"] = field(default="medRes", metadata=meta(label="Resolution function"))  # eq. 5
    resolution_factor: float = field(default=1.0, metadata=bound(0.1, 20))  # 1, 2, 3: medRes, 2x medRes, 3x medRes
    neighbours: int = 1  # +-cells on each axis added around every babbled point
    ball_margin: float = 0.95  # scaled centres lie within this radius of the unit ball


@dataclass
class BundleConf:
    """Pass 3 (paper V-C, eq. 1, Alg. 1)."""

    phi: int = field(default=3, metadata=bound(1, 50))  # bundle width: top-phi firing neurons per point
    variant: Literal["lnr", "fix", "par"] = field(default="lnr", metadata=meta(label="variant"))  # Alg. 1
    eta_D: float = 1.0  # eq. 1 learning rate per co-activation (1.0: fix gives exactly 1.0)
    tau_D: float = 1.0e6  # eq. 1 decay time constant, seconds of babbling time
    online: bool = True  # learner: update B from babbling episodes announced on Zenoh
    online_batch: int = 25  # episodes per online update (and new model version)


@dataclass
class PlanConf:
    """Planning (paper V-D, eq. 3, Alg. 2). Paper values: eta_B 0.1, tau_B 1e3, lambda 1e3, 80."""

    mode: Literal["default", "faithful", "faithful-group", "weighted"] = field(default="default", metadata=meta(label="mode"))
    eta_B: float = field(default=0.1, metadata=bound(0.0))
    tau_B: float = field(default=1.0e3, metadata=bound(1e-9, unit="s"))  # > 0
    lam: float = 1.0e3  # lambda of chi = lambda beta + F[r, n]
    max_step: int = field(default=80, metadata=bound(1, 100000))
    spread_per_step: int = field(default=1, metadata=bound(1, 10000))  # eq. 3 updates per planning step (faithful mode)
    # Image of completion: the connected neurons whose decoded hand lies within goal_radius (widened to
    # 1.5 x the nearest one's distance); unreachable beyond reach_tolerance (README, planning table).
    goal_radius: float = field(default=0.005, metadata=bound(1e-4, 1.0, unit="m"))
    goal_seed_waves: int = field(default=8, metadata=bound(0, 1000))  # default mode: latency spread of the graded goal group
    reach_tolerance: float = field(default=0.03, metadata=bound(1e-4, 1.0, unit="m"))
    start_group: int = field(default=4, metadata=bound(1, 1000))  # default mode: start image, the nearest movers in joint positions
    start_fallback: int = field(default=64, metadata=bound(1, 1000))  # no path from those: the nearest reachable of start_group x this
    entry: Literal["none", "nearest"] = "nearest"  # no path from the start image: shared/planning/entry.py
    entry_max_rad: float = field(default=1.0, metadata=bound(0.0, 10.0, unit="rad"))
    max_waves: int = field(default=400, metadata=bound(1, 100000))  # default mode: cap on spreading waves
    smooth: bool = True  # default mode: smooth the decoded joint path before execution
    smooth_sigma: float = field(default=2.0, metadata=bound(0.0, unit="neurons"))  # neurons, Gaussian smoothing width (default mode)
    # around obstacles: a smoothed path the map sees leave clear territory is smoothed with sigma / 2,
    # then sigma / 4, else not at all (shared/planning/clear_smoothing.py; chosen on validation pairs)
    smooth_check: bool = True
    # Obstacles (inhibition.py): a neuron whose body (points or template) is within margin + clearance of one is inhibited;
    # clearance_ladder's larger first, down on no reach; each ladder grown by error_ladder x the body error first, 0 last.
    hand_clearance: float = field(default=0.0, metadata=bound(0.0, 0.2, unit="m"))
    clearance_ladder: tuple[float, ...] = field(default=(), metadata=bound(0.0, 0.2, unit="m"))
    error_ladder: tuple[float, ...] = field(default=(), metadata=bound(0.0, 10.0))  # multiples of Model.body_error (m)
    body: Literal["points", "template"] = field(default="points", metadata=meta(label="body"))
    # whose body prediction the obstacles are checked on: the decoder's (the map's own, the default) or the
    # learned forward model's at each neuron's decoded joints (a model learned with ae.body_model = forward)
    body_source: Literal["decoded", "forward"] = field(default="decoded", metadata=meta(label="body source"))
    # plan.body = template: the palm box as palm_grid x palm_grid spheres per layer, palm_layers layers across
    # its thickness (radius: the half thickness / layers; shared/planning/body_template.py)
    palm_grid: int = field(default=5, metadata=bound(2, 15))
    palm_layers: int = field(default=1, metadata=bound(1, 4))
    facility: float = field(default=1.0, metadata=bound(0.0, 100.0))  # weighted mode: kappa, delay 1 + kappa (1 - F / F_max)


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
class StreamConf:
    """The sim's streamed control (shared/body/stream.py, services/sim/service.py)."""

    clock: Literal["realtime", "lockstep", "off"] = "realtime"  # how a streaming sim's time passes
    watchdog_steps: int = field(default=3, metadata=bound(1, unit="control steps"))  # no fresh command: hold
    max_push: float = field(default=6.0, metadata=bound(0, lo_open=True, unit="rad/s"))  # largest |dq| of one push
    max_force: float = field(default=40.0, metadata=bound(0, lo_open=True, unit="N"))  # largest force push at the hand
    max_force_s: float = field(default=2.0, metadata=bound(0, lo_open=True, unit="s"))  # its longest duration


@dataclass
class CorrectConf:
    """Corrective submovements after the main move (shared/planning/corrections.py); k, budget and backtrack
    were chosen by ``reach tune --keep-plan`` on the validation goals (babble.validation_seed),
    the others by hand on them: docs/measurements/corrections.md."""

    budget: int = field(default=8, metadata=bound(0, unit="submovements"))  # after the main move, at most
    tol_m: float = field(default=0.0005, metadata=bound(0, lo_open=True, unit="m"))  # stop when the seen error is below
    k: int = field(default=4096, metadata=bound(6))  # neurons in the local forward model
    duration_s: float = field(default=0.5, metadata=bound(0, lo_open=True, unit="s"))  # of one submovement
    damping: float = field(default=0.01, metadata=bound(0, unit="m"))  # damped least squares (mu)
    max_step: float = field(default=0.2, metadata=bound(0, lo_open=True, unit="rad"))  # largest joint change of one
    # a step that made things worse: back to the best pose, then retried at half the length, this often
    backtrack: int = field(default=1, metadata=bound(0, 8, unit="retries"))


@dataclass
class EvalConf:
    quick: bool = False
    success_cm: tuple[float, ...] = (1.0, 2.0, 5.0)
    off_arc_offsets: tuple[float, ...] = (0.03, -0.03)  # E6: m above/below, inside/outside
    off_arc5_offsets: tuple[float, ...] = (0.05, -0.05)  # the offarc5 set (issue 11's 5 cm goal), m as off_arc_offsets
    seed: int = 7
    # LWLR inverse-model baseline (shared/evaluation/inverse_models.py): k nearest babbled samples, width in m
    lwlr_k: int = 32
    lwlr_bandwidth: float = 0.01
    lwlr_choose: bool = True  # choose lwlr_k / lwlr_bandwidth per model on the validation goals
    validation_goals: int = 100  # goals of the validation set (babble.validation_seed)
    start_jitter_rad: float = field(default=0.05, metadata=bound(0.0, 1.0, unit="rad"))  # jittered starts (start_sets.py)
    push_rad: float = field(default=0.3, metadata=bound(0.0, 1.0, unit="rad"))  # pushed starts: shoulder joints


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
    correct: CorrectConf = field(default_factory=CorrectConf)
    stream: StreamConf = field(default_factory=StreamConf)
    eval: EvalConf = field(default_factory=EvalConf)
    paths: PathsConf = field(default_factory=PathsConf)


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


# The learner's flags (``reach learn --latent-dim``, the learner's train request) and the keys
# they set; the one mapping of flags to configuration keys.
LEARN_FLAGS = {"latent_dim": "ae.latent_dim", "phi": "bundle.phi", "resolution_factor": "map.resolution_factor",
               "variant": "bundle.variant"}


def assignment(key: str, value: Any) -> str:
    """One override ``section.key=value`` in the syntax :func:`override` reads: a string as it is,
    a number, bool or list as its TOML value."""
    return f"{key}={value if isinstance(value, str) else toml_value(value)}"


def flag_overrides(values: Mapping[str, Any], flags: Mapping[str, str] = LEARN_FLAGS) -> list[str]:
    """The overrides for command-line flags or request fields: ``flags`` maps a flag's name to its
    section.key; a flag absent from ``values`` or None there was not given."""
    return [assignment(key, values[flag]) for flag, key in flags.items() if values.get(flag) is not None]


def changed(base: Config, cfg: Config, sections: tuple[str, ...]) -> list[str]:
    """The overrides that turn ``base`` into ``cfg`` within ``sections`` (what differs, in field order)."""
    b, c = to_dict(base), to_dict(cfg)
    return [assignment(f"{s}.{k}", v) for s in sections for k, v in c[s].items() if b[s][k] != v]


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
    """Raise ConfigError (naming section.key) on values that cannot work: every field against its
    Spec (Literal values, bounds), then the rules that span fields."""
    for sec in fields(cfg):
        section = getattr(cfg, sec.name)
        for name, spec in specs(type(section)).items():
            spec.check(getattr(section, name), f"{sec.name}.{name}")
    if len(cfg.robot.kp) != 5 or len(cfg.robot.kv) != 5:
        raise ConfigError("robot.kp/kv: need 5 gains (J0..J4)")
    if len({cfg.babble.seed, cfg.babble.test_seed, cfg.babble.validation_seed}) != 3:
        raise ConfigError("babble.seed, babble.test_seed and babble.validation_seed must differ "
                          "(training, testing and choosing parameters use separate goals)")
    if cfg.babble.starts not in (1, cfg.task.n_starts):
        raise ConfigError(f"babble.starts: 1 or {cfg.task.n_starts}")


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


def toml_value(v: Any) -> str:
    """A value as TOML text: bools, numbers (repr: exact), strings, lists of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(cfg: Config) -> str:
    """The whole configuration as TOML text (loadable by :func:`load`)."""
    lines = []
    for section, values in to_dict(cfg).items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in values.items()]
        lines.append("")
    return "\n".join(lines)
