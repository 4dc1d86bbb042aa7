"""LTAO approximations (paper §3.3): the noise of each sensor's slopes replaced by the GLS
combination of an asterism (:mod:`lgswfs.stages.asterism`), propagated through the same modal
least-squares reconstructor as the single sensor; a RON sweep; a sub-electron pyramid; the ideal
"Ingot" (a pyramid that sees a non-elongated 1″ spot from every LGS).

Both sensors are combined in slope space, as in paper App. C: the SH's interaction matrix is in
centroids; the pyramid's is S·D_I, with S the local model's slopes operator (unit response to a
pixel's own tilt) and D_I its reduced-intensity matrix. The single pyramid stays the sensitivity
stage's (reduced intensity, validated by the loops); ``pwfs_single_slopes`` is the same sensor in
the slopes route of its GLS, which keeps less information (0.4 mag at 40 m with the stand-in
profile). Scaling the GLS result by the single sensor's intensity/slopes ratio is not done: that
ratio depends on the spot (0.61–0.66 with the stand-in profile, 0.11 with a double-peaked one,
whose slope gains vanish at the focus), so it does not carry over to the GLS combination or to the
Ingot's round spot.

Per-frame noise for N_ph photons and a RON σ: σ²(N_ph, σ) = V_RON σ² / N_ph² + V_γ / N_ph,
V = Σ over the controlled modes of (D⁺ C D⁺ᵀ)_ii for the 2 × 2 block covariances C (RON: σ = 1,
N_ph = 1; photon: N_ph = 1).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..control import noise_propagation_factor
from ..performance import block_noise_sums, limiting_magnitude
from ..photometry import photons
from ..pyramid_local import slopes_matrix
from ..variables import variable


def systems(
    cfg: Mapping[str, Any],
    prediction: xr.Dataset,
    sh_calibration: xr.Dataset,
    pw_sensitivity: xr.Dataset,
    sh_asterism: xr.Dataset,
    pw_asterism: xr.Dataset,
) -> dict[str, tuple[float, float, float]]:
    """(V_RON, V_γ, photon fraction) of the single sensors (read from the ``prediction``
    dataset, which computed them for fig_CL_40m), the LTAO approximations and Ingot."""
    single = {
        c: tuple(float(prediction[v].sel(case=c)) for v in ("v_ron", "v_photon", "photon_fraction"))
        for c in ("sh_lgs", "pwfs_lgs")
    }
    D_sh = sh_calibration["interaction_matrix"].values
    S = slopes_matrix(pw_sensitivity["slopes_coefficient"].values)
    D_pw = np.asarray(S @ pw_sensitivity["interaction_matrix"].values)
    r_ron, r_ph = pw_asterism["round_cov_ron"].values, pw_asterism["round_cov_photon"].values
    n = pw_asterism.sizes["lgs"]
    fraction = single["pwfs_lgs"][2]  # the slopes are formed from the same pixels

    # the pyramid's three systems share D_pw: one factorisation for the six covariances
    pw = block_noise_sums(
        D_pw,
        pw_sensitivity["slope_cov_ron"].values,
        pw_sensitivity["slope_cov_photon"].values,
        pw_asterism["gls_cov_ron"].values,
        pw_asterism["gls_cov_photon"].values,
        r_ron / n,
        r_ph / n,
    )
    sh_ltao = block_noise_sums(
        D_sh, sh_asterism["gls_cov_ron"].values, sh_asterism["gls_cov_photon"].values
    )
    return {
        "sh_single": single["sh_lgs"],
        "sh_ltao": (*sh_ltao, 1.0),
        "pwfs_single": single["pwfs_lgs"],
        "pwfs_single_slopes": (*pw[0:2], fraction),
        "pwfs_ltao": (*pw[2:4], fraction),
        "ingot_ltao": (*pw[4:6], fraction),
    }


def curves(
    cfg: Mapping[str, Any], sums: Mapping[str, tuple[float, float, float]], fit_alias: float
) -> xr.Dataset:
    """SR curves of the systems at the configured RON (and the sub-electron pyramid), limiting
    magnitudes, and the limiting magnitudes of the LTAO systems against RON."""
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    n_ph = photons(cfg["photometry"], mags, cfg["diameter_m"])
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    thr = cfg["limiting_fraction"] * np.exp(-fit_alias)
    ron0, ron_sub = cfg["ron_electrons"], cfg["sub_electron_ron"]
    cases = [*sums, "pwfs_ltao_subelectron"]
    sr = np.empty((len(cases), mags.size))
    lim = np.empty(len(cases))

    def strehl(name: str, ron: float) -> np.ndarray:
        v_ron, v_ph, frac = sums[name]
        n = n_ph * frac
        return np.exp(-fit_alias - delta * (v_ron * ron**2 / n**2 + v_ph / n))

    for i, c in enumerate(cases):
        sr[i] = strehl("pwfs_ltao", ron_sub) if c == "pwfs_ltao_subelectron" else strehl(c, ron0)
        lim[i] = limiting_magnitude(mags, sr[i], thr)
    rons = np.asarray(cfg["ron_sweep_electrons"], dtype=float)
    sweep = np.array(
        [
            [limiting_magnitude(mags, strehl(c, r), thr) for r in rons]
            for c in ("sh_ltao", "pwfs_ltao")
        ]
    )
    diff = sweep[1] - sweep[0]  # PWFS − SH
    cross, note = np.nan, "the SH system is ahead over the whole sweep"
    if diff[0] > 0:
        cross, note = float(rons[0]), "the pyramid system is ahead over the whole sweep"
    else:
        k = np.flatnonzero((diff[:-1] <= 0) & (diff[1:] > 0))
        if k.size:
            j = int(k[0])
            cross = float(rons[j] - diff[j] * (rons[j + 1] - rons[j]) / (diff[j + 1] - diff[j]))
            note = "RON above which the pyramid system is ahead"
    return xr.Dataset(
        {
            "model_strehl": variable("model_strehl", ("sensor_system", "magnitude"), sr),
            "limiting_magnitude": variable("limiting_magnitude", ("sensor_system",), lim),
            "v_ron": variable(
                "v_ron", ("sensor_system",), [sums.get(c, sums["pwfs_ltao"])[0] for c in cases]
            ),
            "v_photon": variable(
                "v_photon", ("sensor_system",), [sums.get(c, sums["pwfs_ltao"])[1] for c in cases]
            ),
            "limiting_magnitude_vs_ron": variable(
                "limiting_magnitude_vs_ron", ("ltao", "ron"), sweep
            ),
        },
        coords={
            "sensor_system": variable(
                "sensor_system", "sensor_system", np.array(cases, dtype=object)
            ),
            "magnitude": variable("magnitude", "magnitude", mags),
            "ltao": variable("ltao", "ltao", np.array(["sh_ltao", "pwfs_ltao"], dtype=object)),
            "ron": variable("ron", "ron", rons),
        },
        attrs={
            "fit_alias": fit_alias,
            "delta": delta,
            "ron_electrons": ron0,
            "sub_electron_ron": ron_sub,
            "ron_pwfs_overtakes_sh": cross,
            "ron_crossing_note": note,
            "diameter_m": cfg["diameter_m"],
        },
    )
