"""The claims table: every headline number of the paper next to the value the pipeline computed.

Each :class:`Claim` quotes the paper (abstract, §2.1–2.3, §3.1–3.3, conclusions, App. C), states
the interval of values that agree with it (the quoted value widened by a tolerance whose basis is
written in the row), and computes its value from the pipeline's datasets. The verdict is

- ``agrees`` when the computed value, widened by 3 of its standard errors (E2E quantities only),
  meets the interval;
- ``differs`` otherwise (the row's note gives the known cause);
- ``reported`` for a quantity the paper does not give (no interval: the value is reported);
- ``not computed`` when an input is missing — the configuration has no telescope of the claim's
  diameter, or a dataset was not made — with the reason; never a placeholder.

A limiting magnitude of a prediction is read with the residual noise model where the
prediction has it (``limiting_magnitude_residual_noise``: the default, the verdict's); the
column ``computed_linear`` gives every claim with the linear model as well.

Tolerances, unless a row says otherwise: a number quoted plainly agrees within half a unit of its
last digit; "about / around / ≈" within the stated width; "almost the same" within 0.25 mag.

Claims find their systems by telescope diameter, not by name, so a configuration with other
names (or the quick profile, whose telescopes are 4 and 12 m) reports what it can compute.

This module is the table (:func:`verdict`, :func:`table`); what a claim is and reads is
:mod:`lgswfs.stages.claim` (:class:`Claim`, :class:`Inputs`); the claims themselves, with the functions that compute their values, are the registry
:data:`lgswfs.stages.claims_registry.CLAIMS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..pipeline.variables import variable
from .claim import Claim, Inputs, NotComputedError
from .claims_registry import CLAIMS

STUDY_ROWS = {
    "abstract.scao_40m_pwfs_minus_sh": "scao_pwfs_minus_sh",
    "abstract.ltao_sh_minus_pwfs": "ltao_sh_minus_pwfs",
}
"""Claims whose spread over the conclusions study is reported (claim id → study variable)."""


def verdict(value: float, sem: float, low: float, high: float) -> str:
    """``agrees`` if [value − 3 sem, value + 3 sem] meets [low, high], else ``differs``;
    ``reported`` for a row without an interval (a quantity the paper does not give)."""
    if np.isnan(low) and np.isnan(high):
        return "reported"
    if not np.isfinite(value):
        return "differs"
    return "agrees" if value + 3 * sem >= low and value - 3 * sem <= high else "differs"


def _value(claim: Claim, inputs: Inputs) -> float:
    """The claim's value with these inputs, NaN if not computed."""
    try:
        return float(claim.compute(inputs)[0])
    except NotComputedError:
        return float("nan")


def table(cfg: Mapping[str, Any], datasets: Mapping[str, xr.Dataset]) -> xr.Dataset:
    """The claims table as a dataset with one row per claim of
    :data:`lgswfs.stages.claims_registry.CLAIMS`, in its order.

    Parameters
    ----------
    cfg : mapping
        :func:`lgswfs.pipeline.config.claims_slice`: names → diameters of the ``sensitivity``,
        ``closed_loop`` and ``predictions`` systems; ``photometry``; ``limiting_fractions`` (each
        claim is computed at each; the verdict uses the first).
    datasets : mapping
        Key → dataset, for whatever this configuration computed: ``ratios``,
        ``sensitivity/{sh,pwfs}/<design>``, ``sensitivity/sh/harmoni``,
        ``sensitivity/sh/harmoni_reference``, ``closed_loop/<system>/<case>``,
        ``fit_alias/<system>``, ``fitting/<system>``, ``noise_propagation``, ``prediction/<system>``,
        ``ltao``, ``asterism/{sh,pwfs}``, ``conclusions``.
    """

    fractions = [float(f) for f in cfg["limiting_fractions"]]
    inputs = [Inputs(cfg, datasets, f) for f in fractions]
    linear = Inputs(cfg, datasets, fractions[0], noise_model="linear")
    rows = []
    at_threshold = []
    for cl in CLAIMS:
        value, sem, v, note, values = _evaluate(cl, inputs, fractions)
        at_threshold.append(values)
        rows.append(
            (
                cl,
                value,
                sem,
                v,
                note,
                *_study_range(cl, v, datasets, fractions[0]),
                _value(cl, linear),
            )
        )
    return _table_dataset(rows, at_threshold, fractions)


def _evaluate(
    cl: Claim, inputs: list[Inputs], fractions: list[float]
) -> tuple[float, float, str, str, list[float]]:
    """One claim at every threshold: its value and standard error at the first (the verdict's),
    the verdict, the note (the claim's detail, its values at the other thresholds where they
    differ, its known cause when it differs), and its values at all thresholds."""
    others_values = [_value(cl, i) for i in inputs[1:]]
    try:
        value, sem, detail = cl.compute(inputs[0])
    except NotComputedError as err:
        return np.nan, np.nan, "not computed", str(err), [np.nan, *others_values]
    values = [float(value), *others_values]
    v = verdict(value, sem, cl.low, cl.high)
    others = [
        f"{x:.3g} at SR fraction {f:g}"
        for f, x in zip(fractions[1:], values[1:], strict=True)
        if not np.isclose(x, value, rtol=1e-9, atol=1e-12, equal_nan=True)
    ]
    if others:
        others[0] = f"{value:.3g} at SR fraction {fractions[0]:g} (the verdict), " + others[0]
    note = "; ".join(x for x in (detail, ", ".join(others), cl.note if v == "differs" else "") if x)
    return value, sem, v, note, values


def _study_range(
    cl: Claim, v: str, datasets: Mapping[str, xr.Dataset], fraction: float
) -> tuple[float, float, str]:
    """For a claim the conclusions study computes in every variant: the lowest and highest value
    over the variants at ``fraction`` and in how many of them the claim agrees, and its value in
    each variant that is neither a sodium profile nor a weighting (e.g. the obstructed pupil)
    (else NaN, NaN, ""), with the residual noise model where the study has it (the verdicts'
    model)."""
    if cl.id not in STUDY_ROWS or "conclusions" not in datasets or v == "not computed":
        return np.nan, np.nan, ""
    study = datasets["conclusions"]
    name = STUDY_ROWS[cl.id]
    y = study.get(f"{name}_residual_noise", study[name])
    y = (y.sel(threshold=fraction) if "threshold" in y.dims else y).values
    n_agree = sum(verdict(float(x), 0.0, cl.low, cl.high) == "agrees" for x in y)
    kinds = study["variant_kind"].values if "variant_kind" in study.coords else []
    others = [
        f"{variant}: {x:.2f}"
        for variant, kind, x in zip(study["variant"].values, kinds, y, strict=False)
        if kind == "override"
    ]
    return (
        float(np.nanmin(y)),
        float(np.nanmax(y)),
        "; ".join([f"agrees in {n_agree} of {y.size} configurations", *others]),
    )


def _table_dataset(
    rows: list[tuple], at_threshold: list[list[float]], fractions: list[float]
) -> xr.Dataset:
    """The table's dataset: rows of (claim, value, sem, verdict, note, study low, study high,
    study verdict, value with the linear noise model), one per claim; ``at_threshold`` the
    values at each threshold."""

    def col(name, values):
        arr = np.asarray(values, dtype=object if isinstance(values[0], str) else float)
        return variable(name, "claim", arr)

    verdicts = [r[3] for r in rows]
    return xr.Dataset(
        {
            "section": col("section", [r[0].section for r in rows]),
            "statement": col("statement", [r[0].statement for r in rows]),
            "paper_value": col("paper_value", [r[0].paper for r in rows]),
            "accepted_low": col("accepted_low", [r[0].low for r in rows]),
            "accepted_high": col("accepted_high", [r[0].high for r in rows]),
            "tolerance": col("tolerance", [r[0].tolerance for r in rows]),
            "computed": col("computed", [r[1] for r in rows]),
            "computed_sem": col("computed_sem", [r[2] for r in rows]),
            "computed_linear": col("computed_linear", [r[8] for r in rows]),
            "computed_at_threshold": variable(
                "computed_at_threshold", ("claim", "threshold"), np.array(at_threshold, dtype=float)
            ),
            "unit": col("unit", [r[0].unit for r in rows]),
            "verdict": col("verdict", verdicts),
            "note": col("note", [r[4] for r in rows]),
            "study_low": col("study_low", [r[5] for r in rows]),
            "study_high": col("study_high", [r[6] for r in rows]),
            "study_verdict": col("study_verdict", [r[7] for r in rows]),
        },
        coords={
            "claim": variable("claim", "claim", np.array([r[0].id for r in rows], dtype=object)),
            "threshold": variable("threshold", "threshold", np.array(fractions)),
        },
        attrs={
            "n_claims": len(rows),
            "n_agree": verdicts.count("agrees"),
            "n_differ": verdicts.count("differs"),
            "n_reported": verdicts.count("reported"),
            "n_not_computed": verdicts.count("not computed"),
        },
    )


def as_dataframe(ds: xr.Dataset) -> Any:
    """The claims table as a pandas DataFrame, one row per claim (the CSV): the value at each
    threshold in a column ``computed_at_<fraction>``."""
    df = ds.drop_vars(["computed_at_threshold", "threshold"]).to_dataframe()
    for t in ds["threshold"].values:
        df[f"computed_at_{t:g}"] = ds["computed_at_threshold"].sel(threshold=t).values
    return df
