"""The package's layers import one way (import-linter contracts in pyproject.toml, checked here
and by CI's `lint-imports`): the physics packages are layers (loop > pyramid > shack_hartmann >
estimation > lgs | optics > atmosphere > units), the pipeline machinery above them, the stages and
figures above it, the CLI on top; no package has an import circle among its modules; figures never
import the stages; a stage imports physics and what the stages share, never another stage. Every
package is under the contracts; stages describe their variables only through the catalogue
(lgswfs.pipeline.variables); no module of the package picks a matplotlib backend (the Snakefile,
the tests and MPLBACKEND do)."""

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
SHARED = {
    "lgswfs.stages.common",
    "lgswfs.stages.loops",
    "lgswfs.stages.claim",
    "lgswfs.stages.claims_registry",
}
"""Stage modules outside the independence contract: what the stages share (helpers, the loops
of a closed-loop system), and the claims stage's types and registry (the data of
``stages.claims``)."""


def _contracts() -> list[dict]:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return tomllib.load(fh)["tool"]["importlinter"]["contracts"]


def _contract(kind: str) -> dict:
    (found,) = [c for c in _contracts() if c["type"] == kind]
    return found


def _children(package) -> set[str]:
    return {m.name for m in pkgutil.iter_modules(package.__path__)}


def test_every_top_level_module_is_a_layer():
    layers = _contract("layers")
    assert layers["containers"] == ["lgswfs"] and layers["exhaustive"]
    named = {name.strip() for layer in layers["layers"] for name in layer.split("|")}
    assert named == _children(lgswfs)


def test_every_package_is_checked_for_import_circles():
    packages = {m.name for m in pkgutil.walk_packages(lgswfs.__path__, "lgswfs.") if m.ispkg} | {
        "lgswfs"
    }
    assert packages == set(_contract("acyclic_siblings")["ancestors"])


def test_every_stage_is_under_the_independence_contract():
    found = {
        m.name
        for m in pkgutil.iter_modules(lgswfs.stages.__path__, "lgswfs.stages.")
        if m.name not in SHARED
    }
    assert found == set(_contract("independence")["modules"])


def test_every_subpackage_states_its_public_names():
    """Each physics package's ``__init__`` re-exports the names its docstring lists, one line
    each (``- :func:`name` — …``), and nothing else."""
    import importlib
    import re

    for layer in _contract("layers")["layers"][3:]:
        for name in (n.strip() for n in layer.split("|")):
            package = importlib.import_module(f"lgswfs.{name}")
            if not hasattr(package, "__path__"):
                continue
            listed = re.findall(r"^- :\w+:`(\w+)`", package.__doc__, flags=re.MULTILINE)
            assert sorted(listed) == sorted(package.__all__), name
            assert all(hasattr(package, n) for n in package.__all__), name


def test_stages_describe_variables_only_through_the_catalogue():
    """No stage writes a units/long_name pair by hand: every variable is
    ``lgswfs.pipeline.variables.variable(name, …)``, so a quantity has one name and one description."""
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


def test_no_function_is_longer_than_80_lines():
    """A function fits on a screen (STYLE): from its ``def`` to its last line, docstring
    included, at most 80 lines, anywhere in the package."""
    long = []
    for path in sorted((ROOT / "src" / "lgswfs").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > 80:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n})")
    assert long == []


def test_every_module_is_in_the_api_reference():
    """Each subpackage's page of the API reference (docs/api/<package>.rst) lists every module
    of the package, so that a new module cannot go undocumented."""
    import re

    for pkg in pkgutil.iter_modules(lgswfs.__path__):
        if not pkg.ispkg:
            continue
        page = (ROOT / "docs" / "api" / f"{pkg.name}.rst").read_text()
        listed = set(re.findall(r"^   (\w+)$", page, re.M))
        path = Path(lgswfs.__path__[0]) / pkg.name
        modules = {m.name for m in pkgutil.iter_modules([str(path)]) if not m.name.startswith("_")}
        assert modules <= listed, f"docs/api/{pkg.name}.rst lacks {sorted(modules - listed)}"
