# Helpers shared by all rules: config validation at start-up, config slices, resources.

import re

from snakemake.exceptions import WorkflowError

from lgswfs.pipeline.config import (
    case_magnitudes,
    claims_slice,
    closed_loop_run_slice,
    closed_loop_slice,
    estimators_loop_slice,
    estimators_slice,
    loop_noise_slice,
    ltao_slice,
    ESTIMATOR_NOISE_MODELS,
    least_squares_twin,
    noise_model_slice,
    noise_model_designs,
    prediction_slice,
    prediction_loops_slice,
    sensor_noise_model_slice,
    ConfigError,
    pyramid_slice,
    shack_hartmann_slice,
    study_slice,
    telescope_slice,
    validate_config,
    variant_configs,
    variant_overrides,
)

_SCHEMA = f"{workflow.basedir}/workflow/schemas/config.schema.yaml"
try:
    _validated = validate_config(config, schema_path=_SCHEMA)
    # name → the configuration with that variant's override (config `variants`,
    # `conclusions_study`); its datasets are under results/variants/<name>/
    VARIANTS = variant_configs(_validated, schema_path=_SCHEMA)
except ConfigError as err:
    raise WorkflowError(f"invalid configuration: {err}") from None
config.clear()
config.update(_validated)

TELESCOPES = list(config["telescopes"])
SINGLE_SPOT_FIGURES = ["fig_SH_DL_test", "fig_SH_gauss_test", "fig_SH_DL_conv_gauss_test"]
SH_DESIGNS = list(config["shack_hartmann"])
PWFS_DESIGNS = list(config["pyramid"])
# fig_SH_sRON: the designs configured for both sensors under the same name, by diameter
SRON_DESIGNS = sorted(
    (d for d in PWFS_DESIGNS if d in config["shack_hartmann"]),
    key=lambda d: config["telescopes"][config["pyramid"][d]["telescope"]]["diameter_m"],
)
# designs shown in the sensitivity figure: all but those made for the open-loop study
SH_SENSITIVITY_DESIGNS = [
    d for d in SH_DESIGNS if d != config["studies"]["open_loop"].get("shack_hartmann")
]


def _alternatives(names):
    return "|".join(re.escape(n) for n in names)


wildcard_constraints:
    vdir=rf"(variants/({_alternatives(VARIANTS)})/)?" if VARIANTS else "(?:)",
    telescope=_alternatives(TELESCOPES),
    sh=_alternatives(SH_DESIGNS),
    pwfs=_alternatives(PWFS_DESIGNS),
    source="lgs|ngs",
    single_spot="fig_SH_DL_test|fig_SH_gauss_test|fig_SH_DL_conv_gauss_test",


# ----------------------------------------------------------------------------------------------
# Variants. The stages of the prediction chain (modes → SH spots → calibration → sensitivity,
# pyramid sensitivity, asterisms, predictions, LTAO) write to results/{vdir}..., with vdir empty
# for the baseline and "variants/<name>/" for a variant. A dataset of a variant is placed in the
# variant's folder when the variant changes the stage's config slice or one of its inputs is the
# variant's; otherwise it is the baseline's dataset, which is read, not computed again.


def _config_of(vdir):
    """The configuration of results/<vdir>: the baseline's ("") or a variant's."""
    return VARIANTS[vdir.split("/")[1]] if vdir else config


def cfg_of(wildcards):
    """The configuration a job belongs to: the baseline's, or its variant's."""
    return _config_of(wildcards.get("vdir", ""))


def _placed(vdir, relpath, stage_slice, upstream=()):
    """results/<vdir><relpath> if the variant changes ``stage_slice(cfg)`` or any ``upstream``
    path is the variant's; results/<relpath> (the baseline's dataset) otherwise."""
    if vdir:
        changed = stage_slice(_config_of(vdir)) != stage_slice(config)
        if changed or any(p.startswith("results/variants/") for p in upstream):
            return f"results/{vdir}{relpath}"
    return f"results/{relpath}"


def _without_lgs(cfg_slice, source):
    """A design's slice as an NGS stage depends on it (the LGS section dropped)."""
    return cfg_slice if source == "lgs" else {k: v for k, v in cfg_slice.items() if k != "lgs"}


def modes_path(vdir, telescope):
    return _placed(vdir, f"modes/{telescope}.nc", lambda c: telescope_slice(c, telescope))


def _sh_slice(sh, source):
    return lambda c: _without_lgs(shack_hartmann_slice(c, sh), source)


def sh_spots_path(vdir, sh, source="lgs"):
    return _placed(vdir, f"spots/sh_{sh}_{source}.nc", _sh_slice(sh, source))


def sh_calibration_path(vdir, sh, source="lgs"):
    up = [sh_spots_path(vdir, sh, source), modes_of_sh(vdir, sh)]
    return _placed(vdir, f"calibration/sh_{sh}_{source}.nc", _sh_slice(sh, source), up)


def sh_sensitivity_path(vdir, sh, source="lgs"):
    up = [sh_spots_path(vdir, sh, source), sh_calibration_path(vdir, sh, source)]
    return _placed(vdir, f"sensitivity/sh_{sh}_{source}.nc", lambda c: None, up)


def modes_of_sh(vdir, design):
    """The modes dataset of the telescope a Shack-Hartmann design sits on."""
    return modes_path(vdir, _config_of(vdir)["shack_hartmann"][design]["telescope"])


def modes_of_pwfs(vdir, design):
    """The modes dataset of the telescope a pyramid design sits on."""
    return modes_path(vdir, _config_of(vdir)["pyramid"][design]["telescope"])


def correction_path(vdir):
    """The pwfs_source_size study: always the baseline's. Its correction of the local model is
    set by the beam's coherence (nearly the same for a 1″ round spot and the elongated LGS: 15.8 %
    and 14.4 % at 8 m), so a variant's local model is corrected by it as it is."""
    return "results/studies/pwfs_source_size.nc"


def pwfs_sensitivity_inputs_of(vdir, pwfs, source):
    """Modes of the design's telescope; with the LGS and the corrected local model, the study
    that measured the correction; with the NGS, a weighted design's least-squares twin (the
    same optics: its interaction matrix is reweighted, not computed again)."""
    cfg = _config_of(vdir)
    out = {"modes": modes_of_pwfs(vdir, pwfs)}
    if source == "lgs" and cfg["pyramid"][pwfs]["lgs_model"] == "local_corrected":
        out["correction"] = correction_path(vdir)
    twin = least_squares_twin(cfg, pwfs) if source == "ngs" else None
    if twin is not None:
        out["twin"] = pwfs_sensitivity_path(vdir, twin, "ngs")
    return out


def pwfs_sensitivity_path(vdir, pwfs, source="lgs"):
    up = list(pwfs_sensitivity_inputs_of(vdir, pwfs, source).values())
    return _placed(
        vdir,
        f"sensitivity/pwfs_{pwfs}_{source}.nc",
        lambda c: _without_lgs(pyramid_slice(c, pwfs), source),
        up,
    )


def pwfs_threads(wildcards):
    """Two threads for the pyramid models that keep two cores busy (the modulated NGS Jacobian,
    the exact 3D-LGS Jacobian: 1.6–1.7 cores measured at 40 m and 8 m), one for the local model
    and for an NGS matrix reweighted from a least-squares twin."""
    cfg = cfg_of(wildcards)
    if wildcards.source == "ngs":
        return 1 if least_squares_twin(cfg, wildcards.pwfs) else 2
    return 2 if cfg["pyramid"][wildcards.pwfs]["lgs_model"] == "diffractive" else 1


def pwfs_sensitivity_inputs(wildcards):
    return pwfs_sensitivity_inputs_of(wildcards.vdir, wildcards.pwfs, wildcards.source)


def sh_output(kind, study):
    """A study's Shack-Hartmann dataset (``spots`` or ``calibration``), with the LGS."""
    path = {"spots": sh_spots_path, "calibration": sh_calibration_path}[kind]
    return path("", study["shack_hartmann"])


def sh_mem_mb(wildcards):
    """Memory of the SH stages: images, kernels, M and the interaction matrix (and its SVD)."""
    cfg = cfg_of(wildcards)
    sh = cfg["shack_hartmann"][wildcards.sh]
    tel = cfg["telescopes"][sh["telescope"]]
    n_sub = 0.8 * sh["n_subapertures"] ** 2
    n_pix = (sh["fov_arcsec"] / sh["pixel_scale_arcsec"]) ** 2
    d = 2 * n_sub * tel["n_modes"] * 8
    return int(2000 + (6 * d + 40 * n_sub * n_pix * 8 + n_sub * 20000 * 8) / 1e6)


def modes_mem_mb(wildcards):
    """Memory of the modes stage: a few dense actuators² matrices plus one FFT batch."""
    tel = cfg_of(wildcards)["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    n_pix = tel["n_subapertures"] * tel["pixels_per_subaperture"]
    fft_batch = 32 * (2 * n_pix) ** 2 * 8 * 3
    return int(1000 + (10 * n_act**2 * 8 + fft_batch) / 1e6)


def modes_runtime_min(wildcards):
    """Wall-clock budget of the modes stage, minutes (about 2 min at 40 m, 4 px/subaperture)."""
    tel = cfg_of(wildcards)["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    return int(10 + 60 * (n_act / 6561) ** 1.5 * (tel["pixels_per_subaperture"] / 4) ** 2)


# End-to-end loops: systems (fig_CL panels), cases, magnitudes
CL_SYSTEMS = list(config["closed_loop"]["systems"])
CL_CASES = ["sh_lgs", "pwfs_lgs", "pwfs_ngs"]


wildcard_constraints:
    system=_alternatives(CL_SYSTEMS) if CL_SYSTEMS else "(?!)",
    case="sh_lgs|pwfs_lgs|pwfs_ngs",
    magnitude=r"m[0-9]+(\.[0-9]+)?|noiseless",


LOOP_NOISE = [
    (system, case)
    for system, cases in config["studies"]["loop_noise"]["systems"].items()
    for case in cases
]
"""(system, case) of the loop-noise study (fig_loop_noise)."""


def loop_noise_outputs():
    return [f"results/studies/loop_noise/{s}/{c}.nc" for s, c in LOOP_NOISE]


def loop_noise_models():
    """The residual noise model of each studied case (its closed-loop noise-model dataset)."""
    return [f"results/closed_loop/{s}/{c}/noise_model.nc" for s, c in LOOP_NOISE]


def cl_magnitudes(system, case):
    """Magnitude labels of a case's runs: m<magnitude> (lgswfs.pipeline.config.case_magnitudes)."""
    return [f"m{m:g}" for m in case_magnitudes(config, system, case)]


def cl_exact_pyramid(system, case):
    """The case senses with the exact 3D-LGS pyramid (its design's lgs_model is diffractive)."""
    pw = config["closed_loop"]["systems"][system]["pyramid"]
    return case == "pwfs_lgs" and config["pyramid"][pw]["lgs_model"] == "diffractive"


def cl_threads(wildcards):
    """Two threads for the exact 3D-LGS pyramid from 16 × 16 pixels (1.85 cores measured at
    8 m), one otherwise: on a smaller pyramid (the small profile's 4 m, 1.6 cores) a second job
    beside it keeps the cores busier."""
    if not cl_exact_pyramid(wildcards.system, wildcards.case):
        return 1
    pw = config["closed_loop"]["systems"][wildcards.system]["pyramid"]
    return 2 if config["pyramid"][pw]["n_subapertures"] >= 16 else 1


def noise_model_threads(wildcards):
    """Two threads for the residual noise models whose sensor keeps two cores busy: the NGS
    pyramid (its diffractive Jacobian about each screen's residual, modes shared between
    threads) and the exact 3D-LGS pyramid; one otherwise."""
    return 2 if wildcards.case == "pwfs_ngs" else cl_threads(wildcards)


def cl_inputs(system, case):
    """Datasets a case of a system reads: ``modes`` and the SH ``spots`` (the weighting masks
    and reference images of its WCoG) + ``calibration`` + ``sensitivity``, or the pyramid
    ``sensitivity``."""
    names = config["closed_loop"]["systems"][system]
    sh, pw = names["shack_hartmann"], names["pyramid"]
    paths = {"modes": modes_of_pwfs("", pw)}
    if case == "sh_lgs":
        paths["spots"] = sh_spots_path("", sh)
        paths["calibration"] = sh_calibration_path("", sh)
        paths["sensitivity"] = sh_sensitivity_path("", sh)
    else:
        paths["sensitivity"] = pwfs_sensitivity_path("", pw, case.rsplit("_", 1)[1])
    return paths


def cl_sensor_inputs(wildcards):
    return cl_inputs(wildcards.system, wildcards.case)


def cl_mem_mb(wildcards):
    """Science grid (16 float64 arrays of it), the modes' influence on the pyramid's pupil
    samples and the sensor model of a system (for the estimators' matched-filter loops: of their
    closed-loop system). Measured max RSS: 0.2 GB (8 m), 0.5 GB (16 m), 0.84 GB (8 m exact
    3D-LGS pyramid), 0.65 GB (16 m loop-noise study)."""
    name = wildcards.system
    if name not in config["closed_loop"]["systems"]:
        name = config["estimators"]["systems"][name]["loop"]["closed_loop"]
    system = config["closed_loop"]["systems"][name]
    tel = config["telescopes"][config["pyramid"][system["pyramid"]]["telescope"]]
    n = tel["n_subapertures"] * config["closed_loop"]["science_samples"]
    mem = 1000 + n**2 * 8 * 16 / 1e6 + tel["n_modes"] * tel["n_subapertures"] ** 2 * 8 * 12 / 1e6
    if cl_exact_pyramid(name, wildcards.get("case", "")):
        mem += 2500  # the exact pyramid's stored f_Δ (0.6 GB at 8 m) and FFT buffers
    return int(mem)


def lgs_size_over_pixel():
    """Smallest LGS beam FWHM of the pyramid designs in λ / pupil pixel (the local model's
    coherence parameter), to which the convergence study extrapolates."""
    sizes = [
        config["lgs"]["beam_fwhm_arcsec"]
        / (config["wavelength_sensing_m"] * 206264.806 * pw["n_subapertures"] / config["telescopes"][pw["telescope"]]["diameter_m"])
        for pw in config["pyramid"].values()
    ]
    return min(sizes) if sizes else 4.0


# the pyramid design of the exact-vs-fast model study (fig_pwfs_source_size), or None
HARMONI = {
    role: design
    for role, design in config["studies"]["harmoni"].items()
    if {"shack_hartmann", "reference"} <= set(config["studies"]["harmoni"])
}
"""studies.harmoni: role (shack_hartmann, reference, cropped, pyramid) → design; empty when the
study is off."""


def harmoni_inputs(wildcards):
    """fig_SH_HARMONI's sensitivity datasets, by role."""
    return {
        role: (pwfs_sensitivity_path if role == "pyramid" else sh_sensitivity_path)("", design)
        for role, design in HARMONI.items()
    }


PWFS_SOURCE_SIZE = config["studies"]["pwfs_source_size"].get("pyramid")
# Beyond the paper: the systems whose estimators are compared (workflow/rules/estimators.smk)
ESTIMATOR_SYSTEMS = list(config["estimators"]["systems"])
ESTIMATOR_LOOPS = [s for s in ESTIMATOR_SYSTEMS if "loop" in config["estimators"]["systems"][s]]
PWFS_SOURCE_TRANSFER = config["studies"]["pwfs_source_size"].get("transfer_from")


def source_size_slice(design):
    """Config slice of the source-size study on a pyramid design (the study's section under
    ``study``)."""
    return {**pyramid_slice(config, design), "study": config["studies"]["pwfs_source_size"]}


def source_size_inputs(wildcards):
    """Modes of the studied design's telescope and of the transfer design's, and the design's
    exact LGS sensitivity when the pipeline computes it (read, not computed again)."""
    out = {"modes": modes_of_pwfs("", PWFS_SOURCE_SIZE)}
    if PWFS_SOURCE_TRANSFER:
        out["transfer_modes"] = modes_of_pwfs("", PWFS_SOURCE_TRANSFER)
    if config["pyramid"][PWFS_SOURCE_SIZE]["lgs_model"] == "diffractive":
        out["lgs_sensitivity"] = pwfs_sensitivity_path("", PWFS_SOURCE_SIZE, "lgs")
    out["ngs_sensitivity"] = pwfs_sensitivity_path("", PWFS_SOURCE_SIZE, "ngs")
    return out


# LTAO: the designs whose asterism of LGS is combined by GLS
LTAO = {k: config["ltao"].get(k) for k in ("shack_hartmann", "pyramid")}
ASTERISM_DESIGNS = [d for d in LTAO.values() if d is not None] or ["(?!)"]


def asterism_slice_of(cfg, family, design):
    """Config slice of an asterism job: the design's slice and the number of LGS."""
    if family == "sh":
        cfg_slice = shack_hartmann_slice(cfg, design)
    else:
        cfg_slice = pyramid_slice(cfg, design)
    return {**cfg_slice, "n_lgs": cfg["ltao"]["n_lgs"]}


def asterism_slice(wildcards):
    return asterism_slice_of(cfg_of(wildcards), wildcards.family, wildcards.design)


def asterism_inputs_of(vdir, family, design):
    """The design's LGS sensitivity: the covariances of the asterism's first launcher."""
    if family == "sh":
        return {"sensitivity": sh_sensitivity_path(vdir, design)}
    return {"sensitivity": pwfs_sensitivity_path(vdir, design)}


def asterism_path(vdir, family, design):
    return _placed(
        vdir,
        f"asterism/{family}_{design}.nc",
        lambda c: asterism_slice_of(c, family, design),
        asterism_inputs_of(vdir, family, design).values(),
    )


def table_path(vdir):
    """tab_SignalVariances of the two LTAO designs."""
    up = [asterism_path(vdir, "sh", LTAO["shack_hartmann"]), asterism_path(vdir, "pwfs", LTAO["pyramid"])]
    return _placed(vdir, "tables/tab_SignalVariances.nc", lambda c: None, up)


# Predictions: model curves of the systems without loops
PREDICTIONS = list(config["predictions"]["systems"])
# the prediction systems with the residual noise model and their (case, sensor design) pairs:
# one noise-model job each; a variant's the baseline's unless predictions.noise_model.variants is
# "own" and the variant changes the sensor
NOISE_MODEL_PREDICTIONS = list(config["predictions"]["noise_model"]["systems"])
# E2E loops on a prediction's telescope (opt-in target prediction_loops)
LOOP_PREDICTIONS = list(config["predictions"]["loops"]["systems"])
LOOP_PREDICTION_CASES = list(config["predictions"]["loops"]["cases"])


def prediction_loop_inputs(wildcards):
    """The sensor datasets of a case's loop on a prediction's telescope (its SH or pyramid)."""
    system = config["predictions"]["systems"][wildcards.prediction]
    return sensor_inputs_of("", wildcards.case, system[case_section(wildcards.case)])


def prediction_loop_runs(wildcards):
    return expand(
        "results/predictions/loops/{prediction}/{case}/screen{screen}.nc",
        prediction=wildcards.prediction,
        case=wildcards.case,
        screen=range(1, config["predictions"]["loops"]["cases"][wildcards.case]["screens"] + 1),
    )


def prediction_loop_mem_mb(wildcards):
    """The interaction matrix and reconstructor (about 5 copies of D in all; 4.2 GB measured
    for the 40 m NGS pyramid) besides the grid and mirror."""
    family = case_section(wildcards.case)
    design = config["predictions"]["systems"][wildcards.prediction][family]
    tel = config["telescopes"][config[family][design]["telescope"]]
    d_mb = 4 * tel["n_subapertures"] ** 2 * tel["n_modes"] * 8 / 1e6
    return int(1500 + 5 * d_mb)


def prediction_loops_outputs():
    """Every summary and figure of the loops on the predictions' telescopes."""
    out = expand(
        "results/predictions/loops/{p}_{case}.nc", p=LOOP_PREDICTIONS, case=LOOP_PREDICTION_CASES
    )
    return out + expand("results/figures/fig_CL_{p}_loops.png", p=LOOP_PREDICTIONS)
NOISE_MODEL_DESIGNS = noise_model_designs(config)


def fit_alias_path(system):
    """fit + alias of a closed-loop system: the baseline's (variants may not change it)."""
    return f"results/closed_loop/{system}/fit_alias.nc"


def sensor_inputs_of(vdir, case, design):
    """The datasets of a sensor design in a case as its loops would read them."""
    if case == "sh_lgs":
        return {
            "modes": modes_of_sh(vdir, design),
            "spots": sh_spots_path(vdir, design),
            "calibration": sh_calibration_path(vdir, design),
            "sensitivity": sh_sensitivity_path(vdir, design),
        }
    return {
        "modes": modes_of_pwfs(vdir, design),
        "sensitivity": pwfs_sensitivity_path(vdir, design, case.rsplit("_", 1)[1]),
    }


def noise_model_inputs_of(vdir, case, design):
    """The sensor's datasets (:func:`sensor_inputs_of`) and its noise sums where they are its
    loop's (all but a corrected local pyramid model's, whose loop senses with the local model
    itself)."""
    out = sensor_inputs_of(vdir, case, design)
    pyramid = _config_of(vdir)["pyramid"].get(design, {})
    if case != "pwfs_lgs" or pyramid.get("lgs_model") != "local_corrected":
        out["sums"] = noise_sums_path(vdir, case, design)
    return out


def _ngs_without_lgs(cfg_slice, case):
    """A noise model's slice as it depends on the LGS (the NGS pyramid's not at all)."""
    if case != "pwfs_ngs":
        return cfg_slice
    return cfg_slice | {"pyramid": _without_lgs(cfg_slice["pyramid"], "ngs")}


def noise_model_path(vdir, case, design):
    """The residual noise model a variant's prediction reads: the baseline's
    (``predictions.noise_model.variants: baseline``) or, with ``own``, the variant's where it
    changes the sensor."""
    relpath = f"predictions/noise_model/{case}_{design}.nc"
    if _config_of(vdir)["predictions"]["noise_model"]["variants"] == "baseline":
        return f"results/{relpath}"
    return _placed(
        vdir,
        relpath,
        lambda c: _ngs_without_lgs(sensor_noise_model_slice(c, case, design), case),
        noise_model_inputs_of(vdir, case, design).values(),
    )


def noise_sums_slice(cfg, case, design):
    """The slice of a sensor design's noise sums: the design's (an NGS pyramid's without the
    LGS section)."""
    if case == "sh_lgs":
        return shack_hartmann_slice(cfg, design)
    return _without_lgs(pyramid_slice(cfg, design), case.rsplit("_", 1)[1])


def noise_sums_inputs_of(vdir, case, design):
    """The datasets of a sensor's estimator, of those its loops read: the SH's calibration and
    sensitivity, the pyramid's sensitivity with the case's guide star."""
    inputs = sensor_inputs_of(vdir, case, design)
    return {k: v for k, v in inputs.items() if k in ("calibration", "sensitivity")}


def noise_sums_path(vdir, case, design):
    """A sensor's V_RON, V_γ: the variant's only if its sensor datasets are (an NGS pyramid's
    never is for a sodium or weighting variant), so every variant's prediction and LTAO read one
    dataset per sensor."""
    up = noise_sums_inputs_of(vdir, case, design).values()
    return _placed(vdir, f"predictions/noise_sums/{case}_{design}.nc", lambda c: None, up)


def prediction_inputs_of(vdir, prediction):
    """Datasets of the model curves of a prediction system: per case, its sensor's noise sums
    and, if the system has it, its residual noise model."""
    system = config["predictions"]["systems"][prediction]
    out = {}
    for case in CL_CASES:
        design = system["shack_hartmann"] if case == "sh_lgs" else system["pyramid"]
        out[f"sums_{case}"] = noise_sums_path(vdir, case, design)
        if prediction in NOISE_MODEL_PREDICTIONS:
            out[f"noise_model_{case}"] = noise_model_path(vdir, case, design)
    out["fit_alias"] = fit_alias_path(system["fit_alias_from"])
    return out


def prediction_inputs(wildcards):
    return prediction_inputs_of(wildcards.vdir, wildcards.prediction)


def prediction_noise_model_inputs(wildcards):
    return noise_model_inputs_of(wildcards.vdir, wildcards.case, wildcards.design)


def prediction_noise_model_threads(wildcards):
    """Two threads for the NGS pyramid with its cross-talk (the diffractive Jacobian of every
    mode, modes shared between threads: ~1 CPU-h at 40 m), one otherwise."""
    nm = cfg_of(wildcards)["predictions"]["noise_model"]
    return 2 if wildcards.case == "pwfs_ngs" and nm["cross_talk"] else 1


def prediction_noise_model_mem_mb(wildcards):
    """The science grid's influence matrix (≈ 21 actuators per pixel, CSR), the sensor's model
    (3.8–4.6 GB measured at 40 m) and, for the NGS pyramid, its mode maps (every mode's with
    the cross-talk, else those of its selected gains)."""
    cfg = cfg_of(wildcards)
    nm = cfg["predictions"]["noise_model"]
    family = case_section(wildcards.case)
    sensor = cfg[family][wildcards.design]
    tel = cfg["telescopes"][sensor["telescope"]]
    n = tel["n_subapertures"] * cfg["closed_loop"]["science_samples"]
    mem = 2500 + n**2 * 21 * 12 / 1e6 + 4000 * (tel["n_subapertures"] / 80) ** 2
    if wildcards.case == "pwfs_ngs":
        n_maps = tel["n_modes"] if nm["cross_talk"] else nm["ngs_gain_modes"]
        mem += n_maps * (sensor["n_subapertures"] * sensor["pupil_samples"]) ** 2 * 8 * 2 / 1e6
    return int(mem)


def prediction_path(vdir, prediction):
    return _placed(
        vdir,
        f"predictions/{prediction}.nc",
        lambda c: prediction_slice(c, prediction),
        prediction_inputs_of(vdir, prediction).values(),
    )


# LTAO: the designs whose asterism of LGS is combined by GLS
def ltao_pyramid_inputs_of(vdir):
    """Datasets of the LTAO pyramid's systems: its noise sums, sensitivity and asterism."""
    pw = config["ltao"]["pyramid"]
    return {
        "sums": noise_sums_path(vdir, "pwfs_lgs", pw),
        "sensitivity": pwfs_sensitivity_path(vdir, pw),
        "asterism": asterism_path(vdir, "pwfs", pw),
    }


def ltao_pyramid_path(vdir):
    """The pyramid's LTAO systems: the baseline's for a variant that keeps its pyramid."""
    up = ltao_pyramid_inputs_of(vdir).values()
    return _placed(vdir, "predictions/ltao_pyramid.nc", lambda c: None, up)


def ltao_inputs_of(vdir):
    """Datasets of the LTAO curves: the prediction (single-sensor noise), the SH's interaction
    matrix and asterism, the pyramid's systems and fit + alias."""
    lt = config["ltao"]
    sh = lt["shack_hartmann"]
    fit_alias_from = config["predictions"]["systems"][lt["prediction"]]["fit_alias_from"]
    return {
        "prediction": prediction_path(vdir, lt["prediction"]),
        "sh_calibration": sh_calibration_path(vdir, sh),
        "sh_asterism": asterism_path(vdir, "sh", sh),
        "pyramid": ltao_pyramid_path(vdir),
        "fit_alias": fit_alias_path(fit_alias_from),
    }


def ltao_inputs(wildcards):
    return ltao_inputs_of(wildcards.vdir)


def ltao_path(vdir):
    return _placed(vdir, "predictions/ltao.nc", ltao_slice, ltao_inputs_of(vdir).values())


# The conclusions study and the claims table: they need the LTAO systems
HAS_LTAO = None not in LTAO.values() and "prediction" in config["ltao"]
CONCLUSION_VARIANTS = list(VARIANTS) if HAS_LTAO else []


def conclusions_inputs(wildcards):
    """The baseline's prediction, LTAO and tab_SignalVariances datasets, and each variant's
    LTAO and tab_SignalVariances (the baseline's when the variant does not change them)."""
    lt = config["ltao"]
    out = {
        "prediction": prediction_path("", lt["prediction"]),
        "ltao": ltao_path(""),
        "table": table_path(""),
    }
    for v in CONCLUSION_VARIANTS:
        out[f"ltao__{v}"] = ltao_path(f"variants/{v}/")
        out[f"table__{v}"] = table_path(f"variants/{v}/")
    return out


def claims_inputs(wildcards):
    """Every dataset a claim may read that this configuration computes (key → path); a claim
    whose input is absent is reported as not computed, with the reason. Keys are the claims
    stage's dataset keys with their slashes as double underscores (named inputs must be
    identifiers)."""
    out = {}
    if SRON_DESIGNS:
        out["ratios"] = "results/sensitivity/ratios.nc"
        for d in SRON_DESIGNS:
            out[f"sensitivity__sh__{d}"] = sh_sensitivity_path("", d)
            out[f"sensitivity__pwfs__{d}"] = pwfs_sensitivity_path("", d)
    for role, design in HARMONI.items():  # the SH designs of fig_SH_HARMONI
        if role != "pyramid":
            out[f"sensitivity__sh__harmoni_{role}"] = sh_sensitivity_path("", design)
    for s in CL_SYSTEMS:
        out[f"fit_alias__{s}"] = fit_alias_path(s)
        out[f"fitting__{s}"] = f"results/closed_loop/{s}/fitting.nc"
        for c in CL_CASES:
            out[f"closed_loop__{s}__{c}"] = f"results/closed_loop/{s}/{c}.nc"
    if CL_SYSTEMS:
        out["noise_propagation"] = "results/closed_loop/noise_propagation.nc"
    for p in PREDICTIONS:
        out[f"prediction__{p}"] = prediction_path("", p)
    if None not in LTAO.values():
        out["asterism__sh"] = asterism_path("", "sh", LTAO["shack_hartmann"])
        out["asterism__pwfs"] = asterism_path("", "pwfs", LTAO["pyramid"])
    if HAS_LTAO:
        out["ltao"] = ltao_path("")
        if CONCLUSION_VARIANTS:
            out["conclusions"] = "results/studies/conclusions.nc"
    for s in ESTIMATOR_SYSTEMS:
        out[f"estimators__{s}"] = f"results/estimators/{s}.nc"
    return out


def estimators_inputs(wildcards):
    """The system's WCoG and matched-filter SH datasets (and their noise sums), the pyramid's
    LGS sensitivity, fit + alias and, for the systems of ``estimators.noise_model``, each
    design's residual noise model."""
    system = config["estimators"]["systems"][wildcards.system]
    out = {}
    for role in ("shack_hartmann", "matched_filter"):
        d = system[role]
        out[f"{role}_spots"] = sh_spots_path("", d)
        out[f"{role}_calibration"] = sh_calibration_path("", d)
        out[f"{role}_sensitivity"] = sh_sensitivity_path("", d)
        out[f"{role}_noise_sums"] = noise_sums_path("", "sh_lgs", d)
    out["pwfs"] = pwfs_sensitivity_path("", system["pyramid"])
    out["fit_alias"] = fit_alias_path(system["fit_alias_from"])
    if wildcards.system in config["estimators"]["noise_model"]["systems"]:
        for case, role in ESTIMATOR_NOISE_MODELS:
            out[f"noise_model_{role}"] = noise_model_path("", case, system[role])
    return out


def estimators_loop_inputs(wildcards):
    """The matched-filter SH loops of an estimators system: the telescope's modes and the
    matched-filter design's spots, calibration and sensitivity."""
    design = config["estimators"]["systems"][wildcards.system]["matched_filter"]
    return {
        "modes": modes_of_sh("", design),
        "spots": sh_spots_path("", design),
        "calibration": sh_calibration_path("", design),
        "sensitivity": sh_sensitivity_path("", design),
    }


def fig_estimators_inputs(wildcards):
    """The estimators dataset of a system and its matched-filter loops' summary, if any."""
    out = {"estimators": f"results/estimators/{wildcards.system}.nc"}
    if wildcards.system in ESTIMATOR_LOOPS:
        out["loop"] = f"results/estimators/{wildcards.system}/loop.nc"
    return out


def all_outputs():
    """Every final output of the pipeline for the configured cases."""
    out = expand("results/figures/modes_{telescope}.png", telescope=TELESCOPES)
    out += expand("results/figures/sh_spots_{sh}.png", sh=SH_DESIGNS)
    out += expand("results/sensitivity/sh_{sh}_lgs.nc", sh=SH_DESIGNS)
    if SH_SENSITIVITY_DESIGNS:
        out.append("results/figures/sh_sensitivity.png")
    if "shack_hartmann" in config["studies"]["lgs_centroiding"]:
        out.append("results/figures/fig_LGS_Centroiding.png")
    if "shack_hartmann" in config["studies"]["open_loop"]:
        out.append("results/figures/fig_SH_OL_16m.png")
    out += expand("results/figures/{f}.png", f=SINGLE_SPOT_FIGURES)
    out += expand("results/sensitivity/pwfs_{d}_{s}.nc", d=PWFS_DESIGNS, s=["lgs", "ngs"])
    if SRON_DESIGNS:
        out.append("results/figures/fig_SH_sRON.png")
    out.append("results/figures/fig_pwfs_lgs_model_convergence.png")
    if PWFS_SOURCE_SIZE:
        out.append("results/figures/fig_pwfs_source_size.png")
    if HARMONI:
        out.append("results/figures/fig_SH_HARMONI.png")
    if config["closed_loop"]["systems"]:
        out.append("results/figures/fig_CL.png")
    out += expand("results/figures/fig_CL_{p}.png", p=PREDICTIONS)
    if None not in LTAO.values():
        out.append("results/tables/tab_SignalVariances.csv")
    if HAS_LTAO:
        out.append("results/figures/fig_CL_LTAO.png")
        if CONCLUSION_VARIANTS:
            out.append("results/figures/fig_conclusions_study.png")
    out += expand("results/figures/fig_estimators_{s}.png", s=ESTIMATOR_SYSTEMS)
    if LOOP_NOISE:
        out.append("results/figures/fig_loop_noise.png")
    out.append("results/claims.csv")
    return out


# Scheduling. Among the jobs that are ready, Snakemake starts those of the highest priority
# first. The full run's critical path is the large telescopes' chain and the exact pyramid's:
# without priorities the 40 m NGS pyramid's Jacobian (10 min on 2 cores) started 60 min into
# the quiet full run of issue 25, the pyramid source-size study (which the corrected 40 m LGS
# pyramid, hence the 40 m estimators, wait for) later still, and the run ended on one core.
# The jobs heading those chains start first; the many short jobs fill the other core.
# Snakemake's default (ILP) selection maximises the summed priority of the jobs it starts, so a
# 2-thread job must outrank two 1-thread jobs: each level is more than twice the next.
PRIORITY_HEAVY = 1000
"""The exact 3D-LGS and modulated NGS pyramid Jacobians, the source-size study, the modes."""
PRIORITY_EXACT_LOOPS = 300
"""The loops and noise model of the exact pyramid-LGS frames (2 threads each, ~15 min)."""
PRIORITY_LARGE = 50
"""Any other job of a design on a telescope of 1000 modes or more (the 40 m chains)."""


def large_priority(cfg, section, design):
    """PRIORITY_LARGE for a design (``cfg[section][design]``) on a telescope of ≥ 1000 modes."""
    telescope = cfg["telescopes"][cfg[section][design]["telescope"]]
    return PRIORITY_LARGE if telescope["n_modes"] >= 1000 else 0


def case_section(case):
    """The config section of a case's sensor design: ``shack_hartmann`` or ``pyramid``."""
    return "shack_hartmann" if case == "sh_lgs" else "pyramid"


def pwfs_priority(wildcards):
    if pwfs_threads(wildcards) == 2:
        return PRIORITY_HEAVY
    return large_priority(cfg_of(wildcards), "pyramid", wildcards.pwfs)


def loop_priority(wildcards):
    return PRIORITY_EXACT_LOOPS if cl_exact_pyramid(wildcards.system, wildcards.case) else 0


def sh_priority(wildcards):
    return large_priority(cfg_of(wildcards), "shack_hartmann", wildcards.sh)


def design_priority(wildcards):
    """Of a job of a case's sensor design (noise sums, residual noise model)."""
    return large_priority(cfg_of(wildcards), case_section(wildcards.case), wildcards.design)


def prediction_priority(wildcards):
    cfg = cfg_of(wildcards)
    sh = cfg["predictions"]["systems"][wildcards.prediction]["shack_hartmann"]
    return large_priority(cfg, "shack_hartmann", sh)


def estimators_priority(wildcards):
    sh = config["estimators"]["systems"][wildcards.system]["shack_hartmann"]
    return large_priority(config, "shack_hartmann", sh)
