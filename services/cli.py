"""`reach`: the command line of the project: the parser (a description, units and examples per
subcommand) and the dispatch; the commands themselves are in services/commands.py."""

from __future__ import annotations

import argparse
import sys

from reach.services import commands, experiment_commands, live_commands, registry
from reach.services.common.cli_args import LazyChoices, add_config_args, add_flags, load_config
from reach.shared import config
from reach.shared.errors import ReachError


class _Parser(argparse.ArgumentParser):
    """argparse, with a refusal in one line that says where the help is (not the usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see `{self.prog} --help`)\n")


class _HelpFormatter(argparse.HelpFormatter):
    """Wraps the description; keeps the examples (the epilog) line by line."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("examples:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _sub(sub, name: str, help: str, description: str, examples: str):
    """A subcommand with a description (units included) and examples (the epilog)."""
    return sub.add_parser(name, help=help, description=description, epilog="examples:\n" + examples,
                          formatter_class=_HelpFormatter)


def main(argv: list[str] | None = None) -> int:
    p = _Parser(
        prog="reach", description="learned, neurally plausible reaching (Mahoor et al., arXiv 1801.00293)",
        epilog="examples:\n  reach up && reach babble --episodes 2400 --starts 8 && reach learn && "
               "reach plan --target 0.45 0.35 0.084 --execute\n  reach experiment E6 --quick --local\n"
               "  reach --set bundle.phi=6 experiment E5\n`reach COMMAND --help` describes each command.",
        formatter_class=_HelpFormatter)
    add_config_args(p)
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND", parser_class=_Parser)

    c = _sub(sub, "config", "print the effective configuration",
             "Print the effective configuration (defaults, then --config, then --set) as JSON, with the 23 "
             "features of a(t) (units and ranges) and the task's geometry (chest frame, m).",
             "  reach config\n  reach --set bundle.phi=6 config --json")
    c.add_argument("--json", action="store_true", help="one line of JSON (default: indented)")
    c.set_defaults(fn=commands.cmd_config)

    c = _sub(sub, "up", "start the router and services under supervisord",
             "Start the Zenoh router, SIMS MuJoCo sims and the services under supervisord (logs and the "
             "supervisord socket under $REACH_HOME, default var/); waits until each announces itself.",
             "  reach up\n  reach up --sims 4 --wait 120\n  reach up --only planner,learner")
    c.add_argument("--sims", type=positive_int, default=2, help="how many sim processes (sim/0..N-1; default 2)")
    c.add_argument("--only", help=f"comma-separated services besides the sims, of {','.join(registry.supervised())} "
                                  f"(default: all)")
    c.add_argument("--wait", type=float, default=60.0, help="seconds to wait for liveliness (0: do not wait)")
    c.set_defaults(fn=commands.cmd_up)

    _sub(sub, "down", "stop everything", "Stop the services and supervisord that `reach up` started.",
         "  reach down").set_defaults(fn=commands.cmd_down)
    _sub(sub, "status", "supervisorctl status and liveliness tokens",
         "Show supervisorctl's status and the services that announce themselves on Zenoh (exit 3: none).",
         "  reach status").set_defaults(fn=commands.cmd_status)

    c = _sub(sub, "sim-check", "fk and execute against a running sim",
             "Forward kinematics of one pose and a 2 s minimum-jerk reach executed on a running sim; prints "
             "the hand (chest frame, m), the execution's speed and the final hand's distance (mm) from the fk.",
             "  reach sim-check\n  reach sim-check --id 1")
    c.add_argument("--id", type=int, default=0, help="which sim (sim/<id>; default 0)")
    c.set_defaults(fn=commands.cmd_sim_check)

    c = _sub(sub, "babble", "motor babbling: a training set, or test goals with --test/--kind",
             "Motor babbling: random reaches from the start poses to goals on the arc (chest frame; the arc "
             "is 0.50 m in radius, 0.15 m below the left shoulder), planned by the oracle (IK + minimum jerk "
             "with a random via-point) and executed on every live sim; each episode is stored under "
             "$REACH_HOME/data/<kind>-s<starts>-n<episodes>-seed<seed>/ (train-chained<L>-... and "
             "train-random-start-... for the other strategies). A rerun resumes.",
             "  reach babble --episodes 2400 --starts 8\n  reach babble --test --starts 8\n"
             "  reach babble --kind heldout --starts 8\n  reach babble --local --episodes 200 --sims 2\n"
             "  reach babble --episodes 2400 --starts 8 --strategy chained --chain-length 20")
    c.add_argument("--episodes", type=positive_int,
                   help="episodes, >= 1 (default: babble.episodes for training, the paper's test sizes for "
                        "test sets)")
    c.add_argument("--starts", type=int, default=1,
                   help=f"1 (fixed start) or task.n_starts ({config.TaskConf().n_starts}): babble.starts")
    c.add_argument("--seed", type=int, help="episode i draws from default_rng([seed, i]) (default: babble.seed, "
                                            "babble.test_seed for test sets)")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--test", action="store_true", help="held-out test goals with oracle trajectories")
    g.add_argument("--kind", choices=LazyChoices(_babble_kinds),
                   help="heldout: E6 test goals from held-out starts; offarc: E6 goals off the arc (3 cm), offarc5: 5 cm off")
    c.add_argument("--strategy", choices=config.choices(config.BabbleConf, "strategy"),
                   help="training sets: where each episode starts; paper: a babbled start, chained: where the "
                        "previous reach ended (no reset), random-start: a random pose near the arc, curious: "
                        "goals where competence grows, learning between batches of babble.curious_batch "
                        "(default: babble.strategy)")
    c.add_argument("--chain-length", type=positive_int,
                   help="with --strategy chained: episodes per chain, the first from a babbled start "
                        "(default: babble.chain_length)")
    c.add_argument("--local", action="store_true", help="run in this process (no services needed)")
    c.add_argument("--sims", type=positive_int, default=1, help="with --local: MuJoCo sims in this process "
                                                                "(default 1)")
    c.set_defaults(fn=commands.cmd_babble)

    c = _sub(sub, "learn", "the three passes on a dataset (default: the newest training set)",
             "The three passes of the paper's section V on a babbled dataset: the autoencoder (23 features "
             "-> |A'|), the RBF neural map (resolution in medRes units) and the Hebbian bundles B (width phi); "
             "the model is stored as $REACH_HOME/models/<version>/ and made CURRENT.",
             "  reach learn\n  reach learn --latent-dim 6 --phi 3\n"
             "  reach learn --local --dataset train-s8-n2400-seed1")
    c.add_argument("--dataset", help="a stored dataset's name, e.g. train-s8-n2400-seed1 (default: the newest "
                                     "training set)")
    add_flags(c, config.LEARN_FLAGS, {"latent_dim": "|A'|", "phi": "bundle width",
                                      "resolution_factor": "1, 2, 3 x medRes", "variant": "bundle formation"})
    c.add_argument("--local", action="store_true", help="learn in this process (no services needed)")
    c.set_defaults(fn=commands.cmd_learn)

    c = _sub(sub, "plan", "plan a reach to a Cartesian target (chest frame, m)",
             "Plan a reach with the CURRENT model to a target given in the chest frame in metres (x forward, "
             "y left, z up; the left shoulder is at (0, 0.185, 0.234), the babbling arc at z = 0.084); with "
             "--execute run it on sim 0 and report the final hand's distance from the target (cm).",
             "  reach plan --target 0.45 0.35 0.084\n  reach plan --target 0.45 0.35 0.084 --execute\n"
             "  reach plan --target 0.4 0.1 0.084 --mode faithful --json")
    c.add_argument("--target", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="the target in the chest frame, m (x forward, y left, z up)")
    c.add_argument("--start", type=float, nargs=5, metavar="Q", help="start joints J0..J4 (rad); default: the "
                                                                     "sim's state")
    c.add_argument("--mode", choices=config.choices(config.PlanConf, "mode"), help="plan.mode for this plan")
    c.add_argument("--execute", action="store_true", help="execute on sim 0 and report the distance")
    c.add_argument("--json", action="store_true", help="print the planner's whole reply as one line of JSON "
                                                       "(arrays as lists; m, rad, ms)")
    c.add_argument("--method", choices=("planner", "rrtconnect"), default="planner",
                   help="rrtconnect: the classical pipeline (IK + RRTConnect + time law) in this process, as a reference")
    c.add_argument("--scene", metavar="FILE", help="a TOML scene file of obstacles (shared/body/scene_file.py)")
    c.add_argument("--margin", type=float, help="planning clearance (m), overrides the scene file's")
    c.set_defaults(fn=commands.cmd_plan)

    c = _sub(sub, "reach", "a live closed-loop reach on a streaming sim (the reacher service)",
             "A live reach: the reacher runs the closed loop on the map against the sim's streamed state "
             "(no FK, no IK), then corrective submovements on the hand error the robot sees; prints each "
             "phase and the end (distance in cm, as the sim reports the hand). Another `reach reach` while "
             "one runs changes its goal; --stop removes it (the arm stops within two moves).",
             "  reach reach --target 0.45 0.35 0.084\n  reach reach --target 0.4 0.3 0.1 --corrections 0\n"
             "  reach reach --stop")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--target", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="the target in the chest frame, m (x forward, y left, z up)")
    g.add_argument("--stop", action="store_true", help="remove the running reach's goal")
    c.add_argument("--sim", type=int, default=0, help="which sim (default 0)")
    c.add_argument("--corrections", type=int, help="submovement budget (default: correct.budget; 0: none)")
    c.add_argument("--no-wait", dest="no_wait", action="store_true", help="set the goal and return")
    c.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for the end (default 120)")
    c.set_defaults(fn=live_commands.cmd_reach)

    c = _sub(sub, "push", "push a sim's arm: a joint-velocity impulse now, or a force on the hand for a while",
             "Add a joint-velocity impulse (rad/s, joints J0..J4) to a streaming sim's arm, or push its hand "
             "with a force (N, chest frame: x forward, y left, z up) for --duration seconds, as a push from "
             "outside; a live reach absorbs it (property 4).",
             "  reach push --dq 2 0 0 0 0\n  reach push --dq 0 -1.5 0 1 0 --sim 1\n"
             "  reach push --force 0 0 -30 --duration 0.5")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--dq", type=float, nargs=5, metavar="DQ", help="rad/s per joint J0..J4")
    g.add_argument("--force", type=float, nargs=3, metavar="F", help="N on the hand, chest frame (with --duration)")
    c.add_argument("--duration", type=float, default=0.5, help="seconds the force acts (default 0.5)")
    c.add_argument("--sim", type=int, default=0, help="which sim (default 0)")
    c.set_defaults(fn=live_commands.cmd_push)

    c = _sub(sub, "experiment", "the paper's experiments: E1..E6, E3 (= E3a + E3b), E5b (eta_D), E7 (learning curves), E8 (obstacles), E9 (starts), E10 (growth) or all",
             "The paper's experiments (section VI) and E6, each method on the same test goals; writes "
             "report.md, report.json, figures/, results.jsonl and recording.rrd to the run folder. NAME: "
             "E1 (|A'|), E2 (training size), E3a/E3b (bundle width phi, one / eight starts), E3 (= E3a + E3b), "
             "E4 (map resolution), E5 (bundle formation), E6 (held-out starts, off-arc goals), E5b (eta_D in 1, 0.1, 0.01), E8 (obstacles, with RRTConnect; not in all), "
             "E9 (held-out, jittered and pushed starts; not in all), E7 (= E7a + E7b + E7c: learning curves on "
             "the arc, from held-out starts, off the arc; not in all), E10 (growth: the forearm 10 % longer, online "
             "bundle learning with and without decay; --local only, not in all), or all. "
             "Distances in cm, norm jerk unitless.",
             "  reach experiment E6 --quick --local\n  reach experiment E1 E2 --out runs/e1e2\n"
             "  reach experiment all")
    c.add_argument("names", nargs="+", metavar="NAME", choices=LazyChoices(experiment_commands.experiment_names, experiment_commands.is_experiment),
                   help="E1, E2, E3a, E3b, E3, E4, E5, E5b, E6, E7, E8, E9, E10 or all")
    c.add_argument("--quick", action="store_true", help="small sizes (CI)")
    c.add_argument("--local", action="store_true", help="in this process through the functional core (fast)")
    c.add_argument("--out", help="run folder (default: runs/<time>-<names>)")
    c.add_argument("--keep-up", dest="keep_up", action="store_true", help="leave services it started running")
    c.add_argument("--seeds", help="babbling seeds to run each experiment with, e.g. 1,2,3 (the report gives "
                                   "the spread between them; default: babble.seed)")
    c.add_argument("--train", type=int, metavar="N", help="training trajectories, in place of each named "
                   "experiment's own (2400 with eight starts, 700 with one; E2 varies it itself)")
    c.add_argument("--test", type=int, metavar="N", help="test goals, in place of each named experiment's own")
    c.set_defaults(fn=experiment_commands.cmd_experiment)

    c = _sub(sub, "tune", "choose the default mode's, the corrections', LWLR's (or E8's hand clearance) parameters "
                          "on the validation goals",
             "Score a small grid of the default mode's parameters (plan.goal_radius in m, goal_seed_waves, "
             "start_group, smooth_sigma in neurons), one at a time, by the median end distance (cm) on the "
             "validation goals (babble.validation_seed, used for nothing else), then the corrective "
             "submovements' correct.k and correct.budget by the mean end distance after them, in this process; "
             "prints the choice as --set overrides and writes tune.json. Reported experiments use the configured values "
             "unless you pass those overrides. --obstacles instead chooses the obstacle experiment's "
             "plan.hand_clearance (m) on E8's scenes and pairs over validation goals, by the share of reaches that "
             "reach their goal group without an arm-obstacle contact and end within 2 cm.",
             "  reach tune --quick\n  reach tune --out runs/tune\n  reach tune --keep-plan\n  reach tune --obstacles\n  reach tune --obstacles --arm\n"
             "  reach tune --obstacles --arm --seeds 1,2,3")
    c.add_argument("--quick", action="store_true",
                   help="small sizes (400 training trajectories, 16 goals; --obstacles: 200 goals, 4 reaches per scene)")
    c.add_argument("--out", help="run folder for tune.json (default: runs/tune-<time>)")
    c.add_argument("--keep-plan", dest="keep_plan", action="store_true",
                   help="no plan grid: choose the corrections on the configured plan settings")
    c.add_argument("--obstacles", action="store_true",
                   help="choose the obstacle experiment's clearance, clearance ladder and error ladder instead (E8's five scenes)")
    c.add_argument("--arm", action="store_true",
                   help="with --obstacles: the clearance of planner-arm (its model learned with ae.vision = arm)")
    c.add_argument("--seeds", help="with --obstacles: babbling seeds, e.g. 1,2,3: one model per seed, every "
                                   "choice on all their reaches pooled (default: babble.seed)")
    c.set_defaults(fn=experiment_commands.cmd_tune)

    c = _sub(sub, "view", "open a run's recording in the rerun viewer, or the live stream",
             "Open a run's recording (RUN/recording.rrd, an .rrd, or every .rrd in a folder) in the rerun "
             "viewer, or with no RUN connect to the live proxy that `reach up` supervises. --web serves the "
             "web viewer on 127.0.0.1 without opening a browser (for a headless machine: forward the ports "
             "over ssh).",
             "  reach view runs/demo-20260101-120000\n  reach view --web runs/demo-20260101-120000\n  reach view")
    c.add_argument("run", nargs="?", help="run folder or .rrd file (default: connect to the live proxy)")
    c.add_argument("--proxy", help="live proxy URL (default: $REACH_RERUN_PROXY, else "
                                   "rerun+http://127.0.0.1:$REACH_RERUN_PORT/proxy, port 9876)")
    c.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 (no display needed)")
    c.add_argument("--web-port", dest="web_port", type=int, default=9090,
                   help="the web viewer's HTTP port on 127.0.0.1 (default 9090)")
    c.set_defaults(fn=commands.cmd_view)

    c = _sub(sub, "demo", "the main job: up, babble, learn, plan, evaluate, report, down",
             "The main job: bring the services up, check the sim, babble the eight-start configuration, "
             "learn, evaluate E6 (distances in cm, norm jerk unitless), plan and execute one reach, write the "
             "report and the recording to the run folder, print the summary table, bring everything down.",
             "  reach demo\n  reach demo --quick --out runs/try")
    c.add_argument("--quick", action="store_true", help="small sizes (a few minutes)")
    c.add_argument("--out", help="run folder (default: runs/demo-<time>)")
    c.set_defaults(fn=commands.cmd_demo)

    args = p.parse_args(argv)
    try:
        cfg = load_config(args)
    except OSError as e:  # --config FILE that cannot be read
        print(f"reach: --config {args.config}: {e.strerror or e}: give a readable TOML file", file=sys.stderr)
        return 2
    except ValueError as e:  # a ConfigError, or TOML that does not parse (tomllib's error is a ValueError)
        where = "" if isinstance(e, config.ConfigError) or not args.config else f" in {args.config}"
        print(f"reach: configuration error{where}: {e}", file=sys.stderr)
        return 2
    try:
        return args.fn(args, cfg)
    except config.ConfigError as e:
        print(f"reach: configuration error: {e}", file=sys.stderr)
        return 2
    except ReachError as e:  # no router, no service, an error reply: the message says what to do
        print(f"reach: {e}", file=sys.stderr)
        return 1


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (0 must not silently mean the default)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def _babble_kinds() -> tuple[str, ...]:
    from reach.shared.babbling import babble
    return babble.KINDS


def entry() -> int:
    """The ``reach`` console script: main, then no last full garbage collection. The interpreter's
    collection at exit walked an experiment's objects for minutes after the report was printed
    (seen once, 2026-12-18: a 30-minute E9 on a loaded machine, 4 minutes in gc at exit);
    gc.freeze() leaves what is alive to the process's end."""
    rc = main()
    import gc
    gc.freeze()
    return rc


if __name__ == "__main__":
    sys.exit(entry())
