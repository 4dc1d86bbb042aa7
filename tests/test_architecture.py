"""The package's layers import one way (import-linter contracts in pyproject.toml, checked here
and by CI's `lint-imports`): physics modules never import the stages, the figures or the CLI;
figures never import the stages; a stage imports physics and ``stages.common``, never another
stage. Every module is under its contract; stages describe their variables only through the
catalogue (lgswfs.variables); no module of the package picks a matplotlib backend (the
Snakefile, the tests and MPLBACKEND do)."""

from __future__ import annotations

import ast
import pkgutil
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import lgswfs
import lgswfs.stages

ROOT = Path(__file__).resolve().parents[1]
NOT_PHYSICS = ("lgswfs.stages", "lgswfs.figures", "lgswfs.cli")
SHARED = {"lgswfs.stages.common", "lgswfs.stages.claims_registry"}
"""Stage modules outside the independence contract: what the stages share, and the claims
stage's registry (the data of ``stages.claims``)."""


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


def test_every_stage_is_under_the_independence_contract():
    (stages,) = [c for c in _contracts() if c["type"] == "independence"]
    found = {
        m.name
        for m in pkgutil.iter_modules(lgswfs.stages.__path__, "lgswfs.stages.")
        if m.name not in SHARED
    }
    assert found == set(stages["modules"])


def test_stages_describe_variables_only_through_the_catalogue():
    """No stage writes a units/long_name pair by hand: every variable is
    ``lgswfs.variables.variable(name, …)``, so a quantity has one name and one description."""
    offenders = []
    for path in sorted((ROOT / "src" / "lgswfs" / "stages").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Dict) and any(
                isinstance(k, ast.Constant) and k.value == "long_name" for k in node.keys
            ):
                offenders.append(f"{path.name}:{node.lineno}")
    assert offenders == []


def test_variables_are_stored_under_their_catalogued_name():
    """``"key": variable("name", …)`` and ``key=variable("name", …)`` with key == name."""
    offenders = []
    for path in sorted((ROOT / "src" / "lgswfs").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            pairs = []
            if isinstance(node, ast.Dict):
                pairs = [
                    (k.value, v)
                    for k, v in zip(node.keys, node.values, strict=True)
                    if isinstance(k, ast.Constant)
                ]
            elif isinstance(node, ast.Call):
                pairs = [(kw.arg, kw.value) for kw in node.keywords if kw.arg]
            for key, value in pairs:
                if (
                    isinstance(value, ast.Call)
                    and getattr(value.func, "id", None) == "variable"
                    and value.args
                    and isinstance(value.args[0], ast.Constant)
                    and value.args[0].value != key
                ):
                    offenders.append(f"{path.name}:{node.lineno} {key} ≠ {value.args[0].value}")
    assert offenders == []


def test_no_module_chooses_a_matplotlib_backend():
    offenders = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "src" / "lgswfs").rglob("*.py")
        if "matplotlib.use(" in p.read_text()
    ]
    assert offenders == []


LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


@pytest.mark.skipif(
    not LINT_IMPORTS.exists() and shutil.which("lint-imports") is None,
    reason="import-linter is not installed (pip install -e '.[test]')",
)
def test_import_contracts_are_kept():
    exe = str(LINT_IMPORTS) if LINT_IMPORTS.exists() else "lint-imports"
    out = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-3000:]
