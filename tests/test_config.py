"""Configuration schema and consistency checks: good configs pass, bad ones name the key."""

import copy
import subprocess
import sys

import pytest
import yaml

from lgswfs.config import ConfigError, telescope_slice, validate_config


@pytest.fixture(scope="module")
def paper(repo):
    with open(repo / "config" / "config.yaml") as fh:
        return yaml.safe_load(fh)


def test_paper_config_is_valid_and_matches_table_1(paper):
    cfg = validate_config(paper)
    assert cfg["telescopes"]["8m"]["n_subapertures"] == 16
    assert cfg["telescopes"]["16m"]["n_modes"] == 700
    assert cfg["photometry"]["zero_point_photons_per_s_per_m2"] == pytest.approx(8.96e9)
    assert cfg["shack_hartmann"]["16m"]["fov_arcsec"] == 10.0
    assert cfg["loop"] == {"gain": 0.3, "delay_frames": 2, "noise_propagation": "transfer_function"}


def test_quick_config_is_valid(repo):
    with open(repo / "config" / "quick.yaml") as fh:
        cfg = validate_config(yaml.safe_load(fh))
    assert cfg["detector"]["ron_electrons"] == 2.0  # schema default = the paper's value


def test_defaults_are_filled():
    cfg = validate_config(
        {"telescopes": {"t": {"diameter_m": 2.0, "n_subapertures": 4, "n_modes": 10}}}
    )
    assert cfg["telescopes"]["t"]["mechanical_coupling"] == 0.35
    assert cfg["lgs"]["sodium_profile"]["kind"] == "top_hat_peak"
    assert cfg["atmosphere"]["L0_m"] == 25.0


def test_input_is_not_mutated(paper):
    before = copy.deepcopy(paper)
    validate_config(paper)
    assert paper == before


def _set(cfg, dotted, value):
    *head, last = dotted.split(".")
    node = cfg
    for k in head:
        node = node[k]
    node[last] = value


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("detector.ron_electrons", -1.0),
        ("telescopes.8m.n_modes", 400),  # 17×17 DM: 221 valid actuators
        ("telescopes.8m.diameter_m", -8.0),
        ("telescopes.8m.mechanical_coupling", 1.5),
        ("shack_hartmann.8m.fov_arcsec", 0.2),  # smaller than the 0.5″ pixel
        ("shack_hartmann.8m.telescope", "30m"),  # no such telescope
        ("pyramid.16m.telescope", "nope"),
        ("lgs.sodium_profile.top_km", 70.0),  # below the bottom of the layer
        ("lgs.sodium_profile.peak_altitude_km", 120.0),
        ("lgs.beam_fwhm_arcsec", 0.0),
        ("loop.noise_propagation", "magic"),
        ("photometry.throughput", 1.5),
        ("telescopes.8m.colour", "blue"),  # unknown key
        ("lgs.launch.radius_fraction", 5.0),  # launcher far outside the pupil
        ("lgs.launch.position_angle_deg", 1000.0),
        ("shack_hartmann.8m.pixel_scale_arcsec", 0.0),
        ("shack_hartmann.8m.pixel_scale_arcsec", 8.0),  # 33 λ/d: the spot fits in one pixel
        ("shack_hartmann.8m.pupil_samples", 1),
        ("lgs.sodium_profile.kind", "flat"),
        ("lgs.zenith_angle_deg", 95.0),
        ("studies.open_loop.shack_hartmann", "nope"),
    ],
)
def test_bad_value_names_the_key(paper, key, value):
    cfg = copy.deepcopy(paper)
    _set(cfg, key, value)
    with pytest.raises(ConfigError) as exc:
        validate_config(cfg)
    assert exc.value.key == key
    assert f"'{key}'" in str(exc.value)


def test_modulation_beyond_the_focal_field_says_what_to_raise(paper):
    """16 × 4 pupil samples give a ±32 λ/D focal field: a 40 λ/D modulation cannot fit."""
    cfg = copy.deepcopy(paper)
    cfg["pyramid"]["8m"]["modulation_lambda_over_d"] = 40.0
    with pytest.raises(ConfigError, match="raise pupil_samples to ≥ 6") as exc:
        validate_config(cfg)
    assert exc.value.key == "pyramid.8m.pupil_samples"


def test_a_study_of_an_unknown_design_is_named(paper):
    cfg = copy.deepcopy(paper)
    cfg["studies"]["pwfs_source_size"]["pyramid"] = "9m"
    with pytest.raises(ConfigError, match="unknown pyramid design '9m'") as exc:
        validate_config(cfg)
    assert exc.value.key == "studies.pwfs_source_size.pyramid"


def test_missing_required_key_is_named(paper):
    cfg = copy.deepcopy(paper)
    del cfg["telescopes"]["16m"]["diameter_m"]
    with pytest.raises(ConfigError, match="telescopes.16m.diameter_m"):
        validate_config(cfg)


def test_telescope_slice_contains_what_modes_reads(paper):
    s = telescope_slice(validate_config(paper), "40m")
    assert s["n_subapertures"] == 80 and s["atmosphere"]["L0_m"] == 25.0 and s["telescope"] == "40m"


@pytest.mark.slow
def test_snakemake_refuses_bad_config_and_writes_nothing(repo, tmp_path, paper):
    """The workflow fails at start-up, naming the key, before any job runs or file is written."""
    cfg = copy.deepcopy(paper)
    cfg["detector"]["ron_electrons"] = -2.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    work = tmp_path / "work"
    work.mkdir()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "--snakefile",
            str(repo / "Snakefile"),
            "--directory",
            str(work),
            "--cores",
            "1",
            "--configfile",
            str(bad),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "detector.ron_electrons" in proc.stdout + proc.stderr
    assert not (work / "results").exists()


def test_multi_peak_lengths_must_match(paper):
    cfg = copy.deepcopy(paper)
    cfg["lgs"]["sodium_profile"] = {
        "kind": "multi_peak",
        "altitudes_km": [85.0, 95.0],
        "fwhms_km": [1.0],
        "weights": [1.0, 1.0],
    }
    with pytest.raises(ConfigError, match="lgs.sodium_profile.weights"):
        validate_config(cfg)
