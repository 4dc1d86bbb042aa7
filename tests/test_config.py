"""Configuration schema and consistency checks: good configs pass, bad ones name the key."""

import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml

from lgswfs.pipeline.config import ConfigError, telescope_slice, validate_config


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


def test_the_residual_noise_model_of_an_unknown_prediction_system_is_named(paper):
    cfg = copy.deepcopy(paper)
    cfg["predictions"]["noise_model"]["systems"] = ["40m", "30m"]
    with pytest.raises(ConfigError, match="'30m' is not a predictions system") as exc:
        validate_config(cfg)
    assert exc.value.key == "predictions.noise_model.systems[1]"


@pytest.mark.parametrize(("family", "design"), [("shack_hartmann", "16m"), ("pyramid", "16m")])
def test_the_ltao_designs_must_be_its_predictions(paper, family, design):
    """The LTAO systems combine the prediction's single sensors: an LTAO design that is not the
    ``ltao.prediction`` system's is refused at start-up, its key named."""
    cfg = copy.deepcopy(paper)
    cfg["ltao"][family] = design
    with pytest.raises(ConfigError, match="is not the .* design of ltao.prediction") as exc:
        validate_config(cfg)
    assert exc.value.key == f"ltao.{family}"


def test_a_sensor_noise_model_slice_overrides_the_closed_loop_settings(paper):
    """The prediction's own screens, draws and switches replace the closed-loop model's; its
    seed, tolerance and gain settings are the closed-loop model's; magnitudes every step; the
    screens are the telescope's (``system``), and only the case's sensor is in the slice."""
    from lgswfs.pipeline.config import sensor_noise_model_slice

    cfg = validate_config(paper)
    s = sensor_noise_model_slice(cfg, "pwfs_ngs", "40m")
    nm = s["noise_model"]
    assert (nm["screens"], nm["draws"], nm["cross_talk"]) == (1, 2, False)
    assert nm["seed"] == cfg["closed_loop"]["noise_model"]["seed"]
    assert "systems" not in nm
    assert s["system"] == s["pyramid"]["telescope"] == "40m" and "shack_hartmann" not in s
    sh = sensor_noise_model_slice(cfg, "sh_lgs", "40m_cl")
    assert sh["system"] == "40m" and "pyramid" not in sh
    assert "cross_talk" not in sh["noise_model"]  # the NGS pyramid's switch reruns only it
    first, last, _ = cfg["predictions"]["magnitude_range"]
    assert s["magnitudes"][0] == first and s["magnitudes"][-1] <= last
    assert np.allclose(np.diff(s["magnitudes"]), nm["magnitude_step"])


def test_a_change_of_the_sh_reruns_only_the_sh_loops(paper):
    """The loop slices of the pyramid cases (closed loops, their noise models, the 40 m loops)
    leave the SH design out: changing it changes the SH loops' slices only."""
    from lgswfs.pipeline.config import (
        closed_loop_run_slice,
        noise_model_slice,
        prediction_loops_slice,
    )

    cfg = validate_config(paper)
    other = copy.deepcopy(cfg)
    other["shack_hartmann"]["8m"]["valid_subaperture_threshold"] = 0.9
    other["shack_hartmann"]["40m_cl"]["valid_subaperture_threshold"] = 0.9
    slices = {
        "run": lambda c, case: closed_loop_run_slice(c, "8m", case),
        "noise model": lambda c, case: noise_model_slice(c, "8m", case),
        "40 m loops": lambda c, case: prediction_loops_slice(c, "40m", case),
    }
    for name, of in slices.items():
        cases = ("pwfs_ngs",) if name == "40 m loops" else ("pwfs_ngs", "pwfs_lgs")
        for case in cases:
            assert of(cfg, case) == of(other, case), (name, case)
        assert of(cfg, "sh_lgs") != of(other, "sh_lgs"), name


def test_prediction_systems_that_share_a_sensor_share_its_noise_model(paper):
    from lgswfs.pipeline.config import noise_model_designs

    cfg = copy.deepcopy(paper)
    cfg["predictions"]["noise_model"]["systems"] = ["40m", "harmoni"]
    pairs = noise_model_designs(validate_config(cfg))
    assert pairs == [
        ("sh_lgs", "40m_cl"),
        ("pwfs_lgs", "40m"),
        ("pwfs_ngs", "40m"),
        ("sh_lgs", "harmoni"),
        ("sh_lgs", "40m_mf"),  # the 40 m estimators' matched filter; their WCoG and pyramid shared
    ]
    # an estimators system that is not one is named
    cfg["estimators"]["noise_model"]["systems"] = ["40m", "30m"]
    with pytest.raises(ConfigError, match=r"estimators\.noise_model\.systems\[1\]"):
        validate_config(cfg)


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


NAMED_MAPS = {"telescopes", "shack_hartmann", "pyramid", "systems", "sodium_profiles", "variants"}
"""Sections whose keys are user-chosen names (of telescopes, designs, systems, profiles)."""


def _config_keys(m, path=()):
    """(path, key) of every key of a validated config, names of named maps excluded."""
    for k, v in m.items():
        if not (path and path[-1] in NAMED_MAPS):
            yield path, k
        if isinstance(v, dict):
            yield from _config_keys(v, (*path, k))


def test_every_config_key_is_read_by_the_code(paper, repo):
    """Every key of the paper's configuration (defaults filled in) appears as a key in the
    package or the workflow (``"key"``, ``'key'`` or ``key=``) outside the schema: a key no code
    names cannot reach a computation. A necessary condition, checked statically: it caught
    Table 1's ``lgs.n_samples``, ``wavelength_science_m`` and the atmosphere's layer altitude and
    wind speed, which the models assume (SR at the sensing wavelength, one static ground layer,
    deterministic quadrature of the LGS) and no rule read."""
    import re

    files = [*(repo / "src").rglob("*.py"), *(repo / "workflow").rglob("*.smk")]
    files += [*(repo / "workflow" / "scripts").rglob("*.py"), repo / "Snakefile"]
    code = "\n".join(p.read_text() for p in files)
    unread = sorted(
        {
            ".".join((*path, k))
            for path, k in _config_keys(validate_config(paper))
            if not re.search(rf"[\"']{re.escape(k)}[\"']|\b{re.escape(k)}=", code)
        }
    )
    assert unread == []


def test_a_profile_file_is_read_into_the_config_and_a_bad_one_named(paper, tmp_path):
    """``kind: file`` becomes the table it holds (so the config slices carry the data and a
    changed file reruns what reads it); a bad file fails at start-up, naming the key and the
    file."""
    cfg = copy.deepcopy(paper)
    cfg["lgs"]["sodium_profile"] = {
        "kind": "file",
        "path": "config/sodium_profiles/sao_jose_dos_campos_1973_2008.csv",
    }
    prof = validate_config(cfg)["lgs"]["sodium_profile"]
    assert prof["kind"] == "tabulated" and prof["source"].endswith("1973_2008.csv")
    assert len(prof["altitudes_km"]) == len(prof["density"]) == 71
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_km,density\n80,1\n90,-1\n100,1\n")
    cfg["lgs"]["sodium_profile"] = {"kind": "file", "path": str(bad)}
    with pytest.raises(ConfigError) as err:
        validate_config(cfg)
    assert err.value.key == "lgs.sodium_profile.path"
    assert "bad.csv" in err.value.message and "non-negative" in err.value.message


def test_peak_variants_of_the_conclusions_study(paper):
    """peak_fractions and peak_fwhms_km change one parameter of the baseline's top_hat_peak each;
    the baseline's own value makes no variant."""
    from lgswfs.pipeline.config import variant_configs

    cfg = copy.deepcopy(paper)
    cfg["conclusions_study"] = {"peak_fractions": [0.0, 0.3], "peak_fwhms_km": [3.0]}
    cfg["variants"] = {}
    vc = variant_configs(validate_config(cfg))
    assert sorted(vc) == ["na_peak_fraction0", "na_peak_fwhm_km3"]
    p = vc["na_peak_fwhm_km3"]["lgs"]["sodium_profile"]
    assert p["peak_fwhm_km"] == 3.0 and p["peak_fraction"] == 0.3
    cfg["lgs"]["sodium_profile"] = {"kind": "gaussian", "altitude_km": 90.0, "fwhm_km": 10.0}
    with pytest.raises(ConfigError, match="only be varied for top_hat_peak"):
        variant_configs(validate_config(cfg))


@pytest.mark.parametrize(
    ("change", "key"),
    [
        # the matched-filter design of an estimators system must be the WCoG design's sensor
        (
            ("shack_hartmann", "8m_mf", "pixel_scale_arcsec", 0.25),
            "estimators.systems.8m.matched_filter",
        ),
        (("shack_hartmann", "8m_mf", "pupil_samples", 8), "estimators.systems.8m.matched_filter"),
        (
            ("shack_hartmann", "8m_mf", "centroiding", "wcog"),
            "estimators.systems.8m.matched_filter",
        ),
        # the LTAO stage combines least-squares pyramids
        (("pyramid", "40m", "estimator", "weighted"), "ltao.pyramid"),
    ],
)
def test_estimator_designs_are_checked(paper, change, key):
    cfg = copy.deepcopy(paper)
    family, design, name, value = change
    cfg[family][design][name] = value
    with pytest.raises(ConfigError) as exc:
        validate_config(cfg)
    assert exc.value.key == key


def test_a_loop_noise_study_of_an_unknown_system_or_case_is_named(paper):
    cfg = copy.deepcopy(paper)
    cfg["studies"]["loop_noise"] = {"systems": {"9m": {"sh_lgs": [10]}}}
    with pytest.raises(ConfigError, match="not a closed-loop system") as exc:
        validate_config(cfg)
    assert exc.value.key == "studies.loop_noise.systems.9m"
    cfg["studies"]["loop_noise"] = {"systems": {"8m": {"sh_ngs": [10]}}}
    with pytest.raises(ConfigError, match="sh_ngs") as exc:
        validate_config(cfg)
    assert exc.value.key.startswith("studies.loop_noise.systems.8m")


def test_a_telescopes_pupil_is_checked_at_start_up(paper):
    """A segmented pupil needs a diameter that holds it, brings its own obstruction, and takes
    only its own dimensions; a pupil that is not one is refused, the key named."""
    cfg = copy.deepcopy(paper)
    cfg["telescopes"]["40m"]["pupil"] = {"kind": "elt"}
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.diameter_m.*40\.17"):
        validate_config(cfg)
    cfg["telescopes"]["40m"]["diameter_m"] = 40.2
    validate_config(cfg)
    cfg["telescopes"]["40m"]["central_obstruction"] = 0.28
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.central_obstruction"):
        validate_config(cfg)
    cfg["telescopes"]["40m"]["central_obstruction"] = 0.0
    cfg["telescopes"]["40m"]["pupil"] = {"kind": "elt", "gap_m": 2.0}  # wider than a segment
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.pupil.*gap"):
        validate_config(cfg)
    cfg["telescopes"]["40m"]["pupil"] = {"kind": "elt", "central_hole_m": 3.0}  # the GMT's
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.pupil.*central_hole_m"):
        validate_config(cfg)
    cfg["telescopes"]["40m"]["pupil"] = {"kind": "circular", "spiders": {"count": 4, "width_m": 30}}
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.pupil.*vane"):
        validate_config(cfg)
    cfg["telescopes"]["40m"]["pupil"] = {"kind": "hexagon"}
    with pytest.raises(ConfigError, match=r"telescopes\.40m\.pupil\.kind"):
        validate_config(cfg)


def test_a_launcher_on_the_lit_pupil_is_refused(paper):
    """On a configured pupil the launcher must not block light: at half the radius of an
    annulus it would (refused, the key named); behind its obstruction (0) or at the edge (1) it
    does not. The paper's circle without a pupil section is not checked."""
    cfg = copy.deepcopy(paper)
    cfg["telescopes"]["8m"]["pupil"] = {"kind": "circular"}
    cfg["telescopes"]["8m"]["central_obstruction"] = 0.3
    cfg["lgs"]["launch"] = {"radius_fraction": 0.5, "position_angle_deg": -90.0}
    with pytest.raises(ConfigError, match=r"lgs\.launch\.radius_fraction.*telescopes\.8m"):
        validate_config(cfg)
    for fraction in (0.0, 1.0):
        cfg["lgs"]["launch"]["radius_fraction"] = fraction
        validate_config(cfg)
