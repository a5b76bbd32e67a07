"""Security campaign (issue 15): calls refused and served by the secured deployment, and the
default deployment's listening sockets.

    .venv/bin/python benchmarks/campaign_secure.py [--connects 5] [--calls 20] [--plans 50]
        [--babbles 3] [--learns 2]   (or: make campaign)

Brings up the secured services (tests/secure_calls.py: a test CA, TLS, a password per user, the
router's access rules; router, sim 0, babbler, learner, planner, a tiny model) on a free port and
counts: connections without the right credentials (--connects of each way: no password, a wrong
one, plain TCP, TLS without our CA) refused; an authenticated client's calls it is not allowed
(--calls each: execute, reset and fk on a sim, serving reach/planner/plan, a forged model
announcement) refused; the authorised calls (--plans plans, --babbles runs, --learns trains each
followed until the planner serves the model) served. Then brings up the default deployment
(`reach up`: supervisord, router, 2 sims and every service, on a free loopback port) and reads
every process's listening sockets from /proc (tests/listening.py). Writes the section
``secure`` of docs/benchmarks.md. The short version is tests/service/test_secure.py and
tests/service/test_limits.py.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
import listening as L  # noqa: E402
import secure_calls as C  # noqa: E402
from conftest import free_port, make_tiny_models  # noqa: E402
from results import table, write_section  # noqa: E402


def secured(args, tmp: Path, tiny_home: Path) -> list[list]:
    """The secured deployment's rows: what was tried, times, refused, served."""
    rows = []
    with C.stack(tmp / "secure-stack", tiny_home) as st:
        s, cfg = st["session"], st["cfg"]
        for name, how in C.refused_ways(st["dir"]).items():
            n = sum(C.connect_refused(st["port"], how) for _ in range(args.connects))
            rows.append(["unauthenticated", f"connect: {name}", args.connects, n, args.connects - n])
        ok = sum(C.connect_accepted(st["port"], st["dir"]) for _ in range(args.connects))
        rows.append(["authorised", "connect: the client's password, TLS with our CA", args.connects, args.connects - ok, ok])
        for what in ("execute", "reset", "fk"):
            n = sum(C.sim_calls_refused(s, [what] * args.calls))
            rows.append(["authenticated, unauthorised", f"query reach/sim/0/{what}", args.calls, n, args.calls - n])
        n = sum(C.impersonation_refused(cfg, s) for _ in range(args.calls))
        rows.append(["authenticated, unauthorised", "serve reach/planner/plan (a plan then gets only the real planner's "
                     "reply)", args.calls, n, args.calls - n])
        n = C.announces_refused(cfg, s, args.calls)
        rows.append(["authenticated, unauthorised", "publish a forged model announcement on reach/learner/announce",
                     args.calls, n, args.calls - n])
        n = sum(C.plans(s) for _ in range(args.plans))
        rows.append(["authorised", "plan", args.plans, args.plans - n, n])
        outs = [C.babbles(s, seed=900 + i) for i in range(args.babbles)]
        rows.append(["authorised", "babble (8 episodes)", args.babbles, 0, len(outs)])
        vs = [C.learns(s, outs[i % len(outs)]["dataset"]) for i in range(args.learns)]
        rows.append(["authorised", "learn, then the planner serves the new model", args.learns, 0, len(set(vs))])
    return rows


def default_deployment(tmp: Path, tiny_home: Path) -> tuple[list[list], int]:
    """`reach up` on a free loopback port: every process's listening sockets; (rows, not loopback)."""
    from reach.services.common import supervise
    from reach.shared import config
    home = tmp / "default-home"
    shutil.copytree(tiny_home, home)
    os.environ.update(REACH_HOME=str(home), RERUN="off")
    cfg = config.load(None, [f"zenoh.router=tcp/127.0.0.1:{free_port()}"])
    rows, outside = [], 0
    try:
        supervise.up(cfg, sims=2, wait=120)
        status = supervise.supervisorctl(home, "status").stdout  # "name  RUNNING  pid 123, uptime ..."
        programs = re.findall(r"^(\S+)\s+RUNNING\s+pid (\d+),", status, re.M)
        if len(programs) != len(status.strip().splitlines()):
            raise RuntimeError(f"not every program is running:\n{status}")
        # supervisord itself serves supervisorctl on a unix socket (deploy/supervisord.conf): none of these
        for name, pid in [("supervisord", str(supervise._pid(home))), *programs]:
            socks = L.listening(int(pid))
            bad = [f"{p} {ip}:{port}" for p, ip, port in socks if not ipaddress.ip_address(ip).is_loopback]
            outside += len(bad)
            rows.append([name, len(socks), ", ".join(sorted({f"{p} {ip}:{port}" for p, ip, port in socks})) or "none",
                         ", ".join(bad) or "none"])
    finally:
        supervise.down(cfg)
    return rows, outside


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connects", type=int, default=5)
    ap.add_argument("--calls", type=int, default=20)
    ap.add_argument("--plans", type=int, default=50)
    ap.add_argument("--babbles", type=int, default=3)
    ap.add_argument("--learns", type=int, default=2)
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone")
    args = ap.parse_args()
    if shutil.which("openssl") is None:
        print("skipped (section left as it was): openssl is not installed, the test CA cannot be made", file=sys.stderr)
        return 0  # as a test skips: make campaign goes on
    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="reach-secure-"))
    tiny_home = make_tiny_models(tmp / "model-home" / "home").parent
    rows = secured(args, tmp, tiny_home)
    sockets, outside = default_deployment(tmp, tiny_home)
    tab = table(["client", "call", "tried", "refused", "served"], rows)
    socks = table(["default deployment: process", "listening sockets", "addresses", "not loopback"], sockets)
    print(tab, socks, sep="\n\n")
    unauth = [r for r in rows if r[0] != "authorised"]
    auth = [r for r in rows if r[0] == "authorised"]
    refused, tried = sum(r[3] for r in unauth), sum(r[2] for r in unauth)
    served, asked = sum(r[4] for r in auth), sum(r[2] for r in auth)
    note = (f"Unauthenticated and unauthorised calls refused: {refused} of {tried}; authorised calls served: {served} of "
            f"{asked}. Refused connections raise zenoh.ZError at open; refused sim queries get no reply at all within "
            f"3 s (the router drops them: access_control in services/common/secure.py); the authenticated client is "
            f"the user `client`. Default deployment: `reach up` (supervisord, deploy/zenoh-router.json5) with "
            f"RERUN=off, {len(sockets)} processes (supervisord and its programs), {outside} sockets on an address that is "
            f"not loopback (TCP in state LISTEN and bound UDP, from /proc/<pid>/net). {time.monotonic() - t0:.0f} s in all.")
    if not args.no_write:
        write_section("secure", tab + "\n\n" + socks,
                      {"title": "secured deployment: calls refused and served, default deployment on loopback (issue 15)",
                       "note": note})
    return 0 if refused == tried and served == asked and outside == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
