"""The pipeline's figures, one module per stage; file names follow the paper's labels.

Each module draws the datasets of its stage and never imports a stage: what a figure needs is in
the datasets it is given. Import the stage's module, e.g.
``from lgswfs.figures import closed_loop as cl_figures``. The backend is the caller's (the
Snakefile and the tests set ``MPLBACKEND=Agg``); nothing in the package calls ``matplotlib.use``.

Figure (``results/figures/<name>.png``) → module: function

- ``modes_{telescope}`` → :mod:`.modes`: ``plot_modes`` (maps of the modes ``mode_picks`` names)
- ``sh_spots_{design}`` → :mod:`.shack_hartmann`: ``plot_spots``
- ``sh_sensitivity`` → :mod:`.shack_hartmann`: ``plot_sensitivity``
- ``fig_LGS_Centroiding`` → :mod:`.sh_studies`: ``plot_lgs_centroiding``
- ``fig_SH_OL_16m`` → :mod:`.sh_studies`: ``plot_open_loop``
- ``fig_SH_sRON`` → :mod:`.sh_studies`: ``plot_sron``
- ``fig_SH_HARMONI`` → :mod:`.sh_studies`: ``plot_harmoni``
- ``fig_SH_DL_test``, ``fig_SH_gauss_test``, ``fig_SH_DL_conv_gauss_test`` (App. A) →
  :mod:`.appendix_a`: ``plot_single_spot``
- ``fig_pwfs_lgs_model_convergence`` → :mod:`.pyramid`: ``plot_pwfs_convergence``
- ``fig_pwfs_source_size`` → :mod:`.pyramid`: ``plot_pwfs_source_size``
- ``fig_CL`` → :mod:`.closed_loop`: ``plot_closed_loop`` (its model curves:
  ``model_strehl_curve``)
- ``fig_CL_noise_validation`` → :mod:`.closed_loop`: ``plot_noise_validation``
- ``fig_loop_noise`` → :mod:`.loop_noise`: ``plot_loop_noise`` (issue 21: δ per mechanism)
- ``fig_CL_{prediction}`` (the paper's ``fig_CL_40m``) → :mod:`.predictions`: ``plot_prediction``
- ``fig_GLSCentroidingVarianceSH``, ``fig_GLSCentroidingVariancePWFS`` → :mod:`.ltao`:
  ``plot_gls_maps``
- ``fig_CL_LTAO`` → :mod:`.ltao`: ``plot_ltao``
- ``fig_conclusions_study`` → :mod:`.ltao`: ``plot_conclusions_study``

Shared by several modules: :mod:`._common` (``CL_STYLE``, the colour and label of each
closed-loop case; ``photons_at``), and :func:`.pyramid.pwfs_lgs_model_note`, the line on a
pyramid LGS model and its measured error that ``fig_SH_sRON`` and ``fig_CL_{prediction}`` print.
"""
