"""The example configurations of real telescopes (config/examples/): each validates against the
schema and plans a complete workflow (a Snakemake dry run) on its own, as a --configfile."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from lgswfs.pipeline.config import validate_config

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "config" / "examples").glob("*.yaml"))


def test_there_are_examples():
    assert EXAMPLES, "config/examples/ holds no *.yaml"


@pytest.fixture(params=EXAMPLES, ids=lambda p: p.stem)
def example(request):
    return request.param


def test_example_validates(example, repo):
    with open(example) as fh:
        raw = yaml.safe_load(fh)
    cfg = validate_config(raw, schema_path=repo / "workflow" / "schemas" / "config.schema.yaml")
    # each example predicts SH vs PWFS for its telescope: prediction systems whose fit + aliasing
    # comes from loops on a smaller telescope with the same pitch (DESIGN §3.7, paper §3.2)
    assert cfg["predictions"]["systems"], f"{example.name}: no predictions system"
    for name, system in cfg["predictions"]["systems"].items():
        sh = cfg["shack_hartmann"][system["shack_hartmann"]]
        loop = cfg["closed_loop"]["systems"][system["fit_alias_from"]]
        tel = cfg["telescopes"][sh["telescope"]]
        loop_tel = cfg["telescopes"][cfg["shack_hartmann"][loop["shack_hartmann"]]["telescope"]]
        pitch = tel["diameter_m"] / tel["n_subapertures"]
        loop_pitch = loop_tel["diameter_m"] / loop_tel["n_subapertures"]
        assert loop_pitch == pytest.approx(pitch, rel=1e-3), f"{example.name}: {name}"
    if "prediction" in cfg["ltao"]:
        assert cfg["ltao"]["prediction"] in cfg["predictions"]["systems"]


def _dry_run(repo, example, workdir, *targets):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "-n",
            "--configfile",
            str(example),
            "-d",
            str(workdir),
            *targets,
        ],
        cwd=repo,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    stats = out.split("Job stats:", 1)[-1].split("Reasons:", 1)[0]
    jobs = {m[0]: int(m[1]) for m in re.findall(r"^(\w+)\s+(\d+)\s*$", stats, re.MULTILINE)}
    assert jobs.get("total"), f"the dry run lists no jobs:\n{out[-3000:]}"
    return jobs


@pytest.mark.slow
def test_example_dry_run(example, repo, tmp_path):
    """The whole workflow (default target) and the prediction figure of each system plan."""
    with open(example) as fh:
        systems = list(yaml.safe_load(fh)["predictions"]["systems"])
    everything = _dry_run(repo, example, tmp_path)
    assert everything["prediction"] == len(systems)
    targets = [f"results/figures/fig_CL_{s}.png" for s in systems]
    prediction = _dry_run(repo, example, tmp_path, *targets)
    assert prediction["prediction"] == len(systems)
    # only what the model curves need: no closed-loop runs beyond fit + aliasing
    assert "closed_loop_run" not in prediction and prediction["fit_alias"] >= 1
    assert prediction["total"] < everything["total"]
    assert not (tmp_path / "results").exists()  # a dry run writes nothing
