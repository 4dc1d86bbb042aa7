# lgswfs — Shack-Hartmann vs pyramid with a laser guide star: the paper's study as a pipeline.
#
#   snakemake --cores 2                                   # the paper's configuration
#   snakemake --cores 2 --configfile config/quick.yaml    # the small, fast profile
#
# Stages live in workflow/rules/ (one .smk each); physics in src/lgswfs/.

import os

from snakemake.utils import min_version

min_version("9.0")

# Figures are drawn headless; the backend is chosen here, never in the package (a user's own
# MPLBACKEND wins). The scripts inherit the environment.
os.environ.setdefault("MPLBACKEND", "Agg")

# Snakemake's scheduler wakes itself once per second per finished job (see the module): at most
# one wake-up pending instead.
from lgswfs.pipeline.scheduler import patch_scheduler

patch_scheduler()


# A --configfile on the command line replaces the default configuration rather than being
# merged into it (pass config/config.yaml first to extend it instead).
if not workflow.overwrite_configfiles:

    configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/modes.smk"
include: "workflow/rules/shack_hartmann.smk"
include: "workflow/rules/sh_studies.smk"
include: "workflow/rules/pyramid.smk"
include: "workflow/rules/closed_loop.smk"
include: "workflow/rules/ltao.smk"
include: "workflow/rules/estimators.smk"
include: "workflow/rules/claims.smk"
include: "workflow/rules/cluster.smk"


# Rules that only draw (or collect) run on the submitting node on a cluster.
localrules:
    all,
    plot_modes,
    plot_sh_spots,
    plot_sh_sensitivity,
    plot_single_spot,
    fig_LGS_Centroiding,
    fig_SH_OL_16m,
    fig_SH_sRON,
    fig_SH_HARMONI,
    fig_pwfs_lgs_model_convergence,
    fig_pwfs_source_size,
    fig_CL,
    fig_CL_prediction,
    fig_GLS,
    fig_CL_LTAO,
    fig_conclusions_study,
    fig_estimators,
    fig_loop_noise,


# A cluster job must fit one node (workflow/rules/cluster.smk): checked before anything is submitted.
onstart:
    check_node_limits()


rule all:
    default_target: True
    input:
        all_outputs(),
