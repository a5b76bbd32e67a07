"""The distribution installs one namespace: every package folder under shared/ and services/ is
listed in pyproject.toml as reach.shared.* / reach.services.*, and importing works by that name."""

from __future__ import annotations

import importlib
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _package_dirs() -> set[str]:
    out = {"reach"}
    for top in ("shared", "services"):
        for init in (REPO / top).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO)
            out.add("reach." + ".".join(rel.parts))
    return out


def test_every_package_folder_is_listed_in_pyproject():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(meta["packages"])
    missing = _package_dirs() - listed
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"
    assert not listed - _package_dirs(), f"listed but absent: {sorted(listed - _package_dirs())}"
    assert meta["package-dir"] == {"reach": "reach", "reach.shared": "shared", "reach.services": "services"}


def test_packages_import_under_the_reach_namespace(tmp_path):
    for name in sorted(_package_dirs()):
        mod = importlib.import_module(name)
        assert Path(mod.__file__).resolve().is_relative_to(REPO), (name, mod.__file__)
    # outside the checkout, the installed distribution gives reach.* and no top-level shared/services
    probe = ("import importlib.util as u, reach.shared.config, reach.services.cli; "
             "print(u.find_spec('shared'), u.find_spec('services'))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["None", "None"], out.stdout
