"""The secured deployment (issue 15): TLS on every link, a user and password per service, and
Zenoh access control on the router.

    python -m reach.services.common.secure DIR          # a test CA, the router's certificate,
                                                         # a password per user (openssl)
    reach --set zenoh.secure_dir=DIR --set zenoh.router=tls/localhost:7447 up

DIR then holds ``ca.pem`` (what every client checks the router against), ``router.pem`` /
``router.key`` (its certificate, for localhost and 127.0.0.1), ``users.txt`` (the router's
user:password dictionary) and ``passwords/<user>`` (each user's own, mode 0600). Nothing of it is
committed: the folder is made on the machine that runs the deployment. For real hosts use a CA
of your own and certificates for the router's host name.

Users are the services' names (sim, babbler, learner, planner, reacher, evaluator: each service
connects as its own) and ``client`` (the CLI and your code). The access rules (``acl``), with
everything not allowed denied:

- only the sims may serve or publish under ``reach/sim/**``; only the babbler, the evaluator, the
  planner (its ``execute``) and the reacher may query the sims or command them;
- each service may serve, publish and declare its liveliness only under its own prefix
  (``reach/<name>/**``, ``reach/alive/<name>/**``): no one can impersonate the planner;
- any authenticated user may query the services other than the sims (plan, babble, learn,
  evaluate, reach), subscribe to anything under ``reach/**`` and see who is alive.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import subprocess
import sys
from pathlib import Path
from typing import Any

from reach.services import registry

CLIENT = "client"
SIM_USERS = ("babbler", "evaluator", "planner", "reacher")  # who may query and command the sims


def users() -> tuple[str, ...]:
    return tuple(e.name for e in registry.SERVICES) + (CLIENT,)


class SecureError(RuntimeError):
    """The secure folder is missing a file, or openssl failed."""


def make(folder: Path, days: int = 30) -> Path:
    """Make ``folder``'s CA, router certificate and passwords (module docstring); returns it."""
    d = Path(folder)
    (d / "passwords").mkdir(parents=True, exist_ok=True)

    def ssl(*args: str) -> None:
        r = subprocess.run(["openssl", *args], capture_output=True, text=True, cwd=d)
        if r.returncode != 0:
            raise SecureError(f"openssl {args[0]} failed: {r.stderr.strip()}")

    ssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", str(days),
        "-subj", "/CN=reach test CA")
    ssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "router.key", "-out", "router.csr", "-subj", "/CN=localhost")
    (d / "san.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    ssl("x509", "-req", "-in", "router.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out",
        "router.pem", "-days", str(days), "-extfile", "san.cnf")
    lines = []
    for u in users():
        pw = secrets.token_urlsafe(18)
        p = d / "passwords" / u
        p.write_text(pw)
        os.chmod(p, 0o600)
        lines.append(f"{u}:{pw}")
    (d / "users.txt").write_text("\n".join(lines) + "\n")
    for f in ("ca.key", "router.key", "users.txt"):
        os.chmod(d / f, 0o600)
    return d


def _file(folder: Path, name: str) -> str:
    p = Path(folder) / name
    if not p.is_file():
        raise SecureError(f"{p} is missing: make the folder with `python -m reach.services.common.secure {folder}`")
    return str(p)


def _rule(rid: str, messages: list[str], keys: list[str], flows: list[str]) -> dict[str, Any]:
    return {"id": rid, "permission": "allow", "messages": messages, "flows": flows, "key_exprs": keys}


def acl() -> dict[str, Any]:
    """The router's access_control section (module docstring), from the registry's names."""
    names = [e.name for e in registry.SERVICES]
    served = [f"reach/{n}/**" for n in names if n != "sim"]
    rules = [
        # everyone: ask the services (not the sims), hear every publication and reply, see who lives
        _rule("ask", ["query"], served, ["ingress"]),
        _rule("hear", ["put", "reply", "declare_queryable", "declare_subscriber", "liveliness_token"],
              ["reach/**"], ["egress"]),
        _rule("listen", ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"], ["reach/**"],
              ["ingress"]),
        # the sims' users: query them, command them
        _rule("use-sims", ["query", "put"], ["reach/sim/**"], ["ingress"]),
    ]
    policies = [{"rules": ["ask", "hear", "listen"], "subjects": ["everyone"]},
                {"rules": ["use-sims"], "subjects": ["sim-users"]}]
    subjects = [{"id": "everyone", "usernames": list(users())},
                {"id": "sim-users", "usernames": list(SIM_USERS)}]
    for n in names:  # each service: its own prefix, to serve, publish, reply and be alive
        rules.append(_rule(f"own-{n}", ["declare_queryable", "put", "reply", "liveliness_token"],
                           [f"reach/{n}/**", f"reach/alive/{n}/**"], ["ingress"]))
        rules.append(_rule(f"served-{n}", ["query"], [f"reach/{n}/**"], ["egress"]))
        subjects.append({"id": f"svc-{n}", "usernames": [n]})
        policies.append({"rules": [f"own-{n}", f"served-{n}"], "subjects": [f"svc-{n}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def apply(conf: Any, folder: str | Path, mode: str, user: str) -> None:
    """Insert TLS, the user's credentials and (router) the dictionary and the ACL into ``conf``
    (a zenoh.Config)."""
    folder = Path(folder)
    if mode == "router":
        conf.insert_json5("transport/link/tls/listen_private_key", json.dumps(_file(folder, "router.key")))
        conf.insert_json5("transport/link/tls/listen_certificate", json.dumps(_file(folder, "router.pem")))
        conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(_file(folder, "users.txt")))
        conf.insert_json5("access_control", json.dumps(acl()))
        return
    conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(_file(folder, "ca.pem")))
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
    conf.insert_json5("transport/auth/usrpwd/password",
                      json.dumps(Path(_file(folder, f"passwords/{user}")).read_text().strip()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reach.services.common.secure", description=__doc__.split("\n\n")[0])
    p.add_argument("folder", help="where to make the CA, the router's certificate and the passwords")
    p.add_argument("--days", type=int, default=30)
    a = p.parse_args(argv)
    d = make(Path(a.folder), a.days)
    print(f"made {d}: ca.pem, router.pem/.key, users.txt, passwords/<user> for {', '.join(users())}")
    print(f"use: reach --set zenoh.secure_dir={d.resolve()} --set zenoh.router=tls/localhost:7447 up")
    return 0


if __name__ == "__main__":
    sys.exit(main())
