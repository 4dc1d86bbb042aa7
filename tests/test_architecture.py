"""The package's layers import one way: physics modules never import the stages, the figures or
the CLI (an import-linter contract in pyproject.toml, checked here and by CI's `lint-imports`);
every physics module is under that contract."""

from __future__ import annotations

import pkgutil
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import lgswfs

ROOT = Path(__file__).resolve().parents[1]
NOT_PHYSICS = ("lgswfs.stages", "lgswfs.figures", "lgswfs.cli")


def _contracts() -> list[dict]:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return tomllib.load(fh)["tool"]["importlinter"]["contracts"]


def test_every_physics_module_is_under_the_contract():
    physics = _contracts()[0]
    assert physics["type"] == "forbidden"
    modules = {
        m.name
        for m in pkgutil.walk_packages(lgswfs.__path__, "lgswfs.")
        if not m.name.startswith(NOT_PHYSICS)
    }
    assert modules == set(physics["source_modules"])


LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


@pytest.mark.skipif(
    not LINT_IMPORTS.exists() and shutil.which("lint-imports") is None,
    reason="import-linter is not installed (pip install -e '.[test]')",
)
def test_import_contracts_are_kept():
    exe = str(LINT_IMPORTS) if LINT_IMPORTS.exists() else "lint-imports"
    out = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-3000:]
