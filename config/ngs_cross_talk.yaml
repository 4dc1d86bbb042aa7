# lgswfs overlay (issue 21): the 40 m NGS pyramid's residual noise model with its cross-talk.
#
#   snakemake --cores 2 --configfile config/config.yaml config/ngs_cross_talk.yaml
#
# Pass config/config.yaml first: a --configfile replaces the default configuration, and this
# file only changes one key of it. The prediction's NGS pyramid then carries the modes'
# cross-talk about the loop's operating point (a 4000-mode diffractive Jacobian and an
# eigen-decomposition per iteration: about 1 CPU-h more at 40 m), as the 8 m and 16 m models do;
# without it (config/config.yaml) its gains are diagonal and its noise 1.45-1.71 times below the
# 40 m loops' (docs/models.md). Only the NGS curves of the predictions change.
predictions:
  noise_model:
    cross_talk: true
