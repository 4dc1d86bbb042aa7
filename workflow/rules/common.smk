# Helpers shared by all rules: config validation at start-up, config slices, resources.

import re

from snakemake.exceptions import WorkflowError

from lgswfs.stages.closed_loop import input_paths as closed_loop_input_paths
from lgswfs.stages import conclusions as conclusions_stage
from lgswfs.config import (
    claims_slice,
    closed_loop_slice,
    ltao_slice,
    prediction_slice,
    ConfigError,
    pyramid_slice,
    shack_hartmann_slice,
    study_slice,
    telescope_slice,
    validate_config,
)

try:
    _validated = validate_config(
        config, schema_path=f"{workflow.basedir}/workflow/schemas/config.schema.yaml"
    )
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
    telescope=_alternatives(TELESCOPES),
    sh=_alternatives(SH_DESIGNS),
    pwfs=_alternatives(PWFS_DESIGNS),
    source="lgs|ngs",
    single_spot="fig_SH_DL_test|fig_SH_gauss_test|fig_SH_DL_conv_gauss_test",


def modes_of_sh(design):
    """The modes dataset of the telescope a Shack-Hartmann design sits on."""
    return f"results/modes/{config['shack_hartmann'][design]['telescope']}.nc"


def sh_output(kind, study):
    """A study's Shack-Hartmann dataset (spots or calibration), with the LGS."""
    return f"results/{kind}/sh_{study['shack_hartmann']}_lgs.nc"


def sh_mem_mb(wildcards):
    """Memory of the SH stages: images, kernels, M and the interaction matrix (and its SVD)."""
    sh = config["shack_hartmann"][wildcards.sh]
    tel = config["telescopes"][sh["telescope"]]
    n_sub = 0.8 * sh["n_subapertures"] ** 2
    n_pix = (sh["fov_arcsec"] / sh["pixel_scale_arcsec"]) ** 2
    d = 2 * n_sub * tel["n_modes"] * 8
    return int(2000 + (6 * d + 40 * n_sub * n_pix * 8 + n_sub * 20000 * 8) / 1e6)


def modes_mem_mb(wildcards):
    """Memory of the modes stage: a few dense actuators² matrices plus one FFT batch."""
    tel = config["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    n_pix = tel["n_subapertures"] * tel["pixels_per_subaperture"]
    fft_batch = 32 * (2 * n_pix) ** 2 * 8 * 3
    return int(1000 + (10 * n_act**2 * 8 + fft_batch) / 1e6)


def modes_runtime_min(wildcards):
    """Wall-clock budget of the modes stage, minutes (about 2 min at 40 m, 4 px/subaperture)."""
    tel = config["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    return int(10 + 60 * (n_act / 6561) ** 1.5 * (tel["pixels_per_subaperture"] / 4) ** 2)


# End-to-end loops: systems (fig_CL panels), cases, magnitudes
CL_SYSTEMS = list(config["closed_loop"]["systems"])
CL_CASES = ["sh_lgs", "pwfs_lgs", "pwfs_ngs"]


wildcard_constraints:
    system=_alternatives(CL_SYSTEMS) if CL_SYSTEMS else "(?!)",
    case="sh_lgs|pwfs_lgs|pwfs_ngs",
    magnitude=r"m[0-9]+(\.[0-9]+)?|noiseless",


def cl_magnitudes(system, case):
    """Magnitude labels of a case's runs: m<magnitude> from lgs.magnitudes or ngs.magnitudes
    (the pyramid-LGS case: the system's pwfs_lgs_magnitudes, when set)."""
    source = case.rsplit("_", 1)[1]
    mags = config[source]["magnitudes"]
    if case == "pwfs_lgs":
        mags = config["closed_loop"]["systems"][system].get("pwfs_lgs_magnitudes", mags)
    return [f"m{m:g}" for m in mags]


def cl_exact_pyramid(system, case):
    """The case senses with the exact 3D-LGS pyramid (its design's lgs_model is diffractive)."""
    pw = config["closed_loop"]["systems"][system]["pyramid"]
    return case == "pwfs_lgs" and config["pyramid"][pw]["lgs_model"] == "diffractive"


def cl_threads(wildcards):
    """Two threads for the exact 3D-LGS pyramid (it keeps both busy), one otherwise."""
    return 2 if cl_exact_pyramid(wildcards.system, wildcards.case) else 1


def cl_inputs(system, case):
    """Modes and the calibrated sensor datasets a case of a system reads."""
    return closed_loop_input_paths(config, system, case)


def cl_sensor_inputs(wildcards):
    return cl_inputs(wildcards.system, wildcards.case)


def cl_mem_mb(wildcards):
    """Science grid, influence matrix and the sensor model of a system."""
    system = config["closed_loop"]["systems"][wildcards.system]
    tel = config["telescopes"][config["pyramid"][system["pyramid"]]["telescope"]]
    n = tel["n_subapertures"] * config["closed_loop"]["science_samples"]
    mem = 1500 + 2e-3 * n**2 * 8 * 4 + tel["n_modes"] * tel["n_subapertures"] ** 2 * 8 * 12 / 1e6
    if cl_exact_pyramid(wildcards.system, wildcards.get("case", "")):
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
PWFS_SOURCE_SIZE = config["studies"]["pwfs_source_size"].get("pyramid")
PWFS_SOURCE_TRANSFER = config["studies"]["pwfs_source_size"].get("transfer_from")


def source_size_slice(design):
    """Config slice of the source-size study on a pyramid design (the study's section under
    ``study``)."""
    return {**pyramid_slice(config, design), "study": config["studies"]["pwfs_source_size"]}


def source_size_inputs(wildcards):
    """Modes of the studied design's telescope and of the transfer design's, and the design's
    exact LGS sensitivity when the pipeline computes it (read, not computed again)."""
    out = {"modes": f"results/modes/{config['pyramid'][PWFS_SOURCE_SIZE]['telescope']}.nc"}
    if PWFS_SOURCE_TRANSFER:
        out["transfer_modes"] = (
            f"results/modes/{config['pyramid'][PWFS_SOURCE_TRANSFER]['telescope']}.nc"
        )
    if config["pyramid"][PWFS_SOURCE_SIZE]["lgs_model"] == "diffractive":
        out["lgs_sensitivity"] = f"results/sensitivity/pwfs_{PWFS_SOURCE_SIZE}_lgs.nc"
    out["ngs_sensitivity"] = f"results/sensitivity/pwfs_{PWFS_SOURCE_SIZE}_ngs.nc"
    return out


def pwfs_sensitivity_inputs(wildcards):
    """Modes of the design's telescope; with the LGS and the corrected local model, the study
    that measured the correction."""
    out = {"modes": f"results/modes/{config['pyramid'][wildcards.pwfs]['telescope']}.nc"}
    if wildcards.source == "lgs" and config["pyramid"][wildcards.pwfs]["lgs_model"] == "local_corrected":
        out["correction"] = "results/studies/pwfs_source_size.nc"
    return out


# LTAO: the designs whose asterism of LGS is combined by GLS
LTAO = {k: config["ltao"].get(k) for k in ("shack_hartmann", "pyramid")}
ASTERISM_DESIGNS = [d for d in LTAO.values() if d is not None] or ["(?!)"]


def asterism_slice(wildcards):
    """Config slice of an asterism job: the design's slice and the number of LGS."""
    if wildcards.family == "sh":
        cfg = shack_hartmann_slice(config, wildcards.design)
    else:
        cfg = pyramid_slice(config, wildcards.design)
    return {**cfg, "n_lgs": config["ltao"]["n_lgs"]}


# Predictions: model curves of the systems without loops
PREDICTIONS = list(config["predictions"]["systems"])


def prediction_inputs(wildcards):
    """Datasets of the model curves of a prediction system: per case, as the loops read them."""
    system = config["predictions"]["systems"][wildcards.prediction]
    sh, pw = system["shack_hartmann"], system["pyramid"]
    return {
        "sh_calibration": f"results/calibration/sh_{sh}_lgs.nc",
        "sh_sensitivity": f"results/sensitivity/sh_{sh}_lgs.nc",
        "pwfs_lgs": f"results/sensitivity/pwfs_{pw}_lgs.nc",
        "pwfs_ngs": f"results/sensitivity/pwfs_{pw}_ngs.nc",
        "fit_alias": f"results/closed_loop/{system['fit_alias_from']}/fit_alias.nc",
    }


def ltao_inputs(wildcards):
    """Datasets of fig_CL_LTAO: the prediction (single-sensor noise), the interaction matrices,
    both asterisms and fit + alias."""
    lt = config["ltao"]
    sh, pw = lt["shack_hartmann"], lt["pyramid"]
    fa = config["predictions"]["systems"][lt["prediction"]]["fit_alias_from"]
    return {
        "prediction": f"results/predictions/{lt['prediction']}.nc",
        "sh_calibration": f"results/calibration/sh_{sh}_lgs.nc",
        "pw_sensitivity": f"results/sensitivity/pwfs_{pw}_lgs.nc",
        "sh_asterism": f"results/asterism/sh_{sh}.nc",
        "pw_asterism": f"results/asterism/pwfs_{pw}.nc",
        "fit_alias": f"results/closed_loop/{fa}/fit_alias.nc",
    }


# The conclusions study and the claims table: they need the LTAO systems
HAS_LTAO = None not in LTAO.values() and "prediction" in config["ltao"]
CONCLUSION_VARIANTS = (
    list(conclusions_stage.variants(config["conclusions_study"])) if HAS_LTAO else []
)


def conclusion_variant_inputs(wildcards):
    """Datasets of one variant job: the modes, fit + alias, and the pipeline's pyramid datasets
    when the variant leaves the pyramid unchanged (a weighting width)."""
    lt = config["ltao"]
    tel = config["shack_hartmann"][lt["shack_hartmann"]]["telescope"]
    fa = config["predictions"]["systems"][lt["prediction"]]["fit_alias_from"]
    out = {"modes": f"results/modes/{tel}.nc", "fit_alias": f"results/closed_loop/{fa}/fit_alias.nc"}
    change = conclusions_stage.variants(config["conclusions_study"])[wildcards.variant]
    if "sodium_profile" not in change:
        out["pw_sensitivity"] = f"results/sensitivity/pwfs_{lt['pyramid']}_lgs.nc"
        out["pw_asterism"] = f"results/asterism/pwfs_{lt['pyramid']}.nc"
    elif config["pyramid"][lt["pyramid"]]["lgs_model"] == "local_corrected":
        out["correction"] = "results/studies/pwfs_source_size.nc"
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
            out[f"sensitivity__sh__{d}"] = f"results/sensitivity/sh_{d}_lgs.nc"
            out[f"sensitivity__pwfs__{d}"] = f"results/sensitivity/pwfs_{d}_lgs.nc"
    if {"40m", "harmoni"} <= set(SH_DESIGNS):  # the designs of fig_SH_HARMONI
        out["sensitivity__sh__harmoni"] = "results/sensitivity/sh_harmoni_lgs.nc"
        out["sensitivity__sh__harmoni_reference"] = "results/sensitivity/sh_40m_lgs.nc"
    for s in CL_SYSTEMS:
        out[f"fit_alias__{s}"] = f"results/closed_loop/{s}/fit_alias.nc"
        out[f"fitting__{s}"] = f"results/closed_loop/{s}/fitting.nc"
        for c in CL_CASES:
            out[f"closed_loop__{s}__{c}"] = f"results/closed_loop/{s}/{c}.nc"
    if CL_SYSTEMS:
        out["noise_propagation"] = "results/closed_loop/noise_propagation.nc"
    for p in PREDICTIONS:
        out[f"prediction__{p}"] = f"results/predictions/{p}.nc"
    if None not in LTAO.values():
        out["asterism__sh"] = f"results/asterism/sh_{LTAO['shack_hartmann']}.nc"
        out["asterism__pwfs"] = f"results/asterism/pwfs_{LTAO['pyramid']}.nc"
    if HAS_LTAO:
        out["ltao"] = "results/predictions/ltao.nc"
        if CONCLUSION_VARIANTS:
            out["conclusions"] = "results/studies/conclusions.nc"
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
    if {"40m", "harmoni"} <= set(SH_DESIGNS) and "40m" in PWFS_DESIGNS:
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
    out.append("results/claims.csv")
    return out
