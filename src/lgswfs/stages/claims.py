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

Tolerances, unless a row says otherwise: a number quoted plainly agrees within half a unit of its
last digit; "about / around / ≈" within the stated width; "almost the same" within 0.25 mag.

Claims find their systems by telescope diameter, not by name, so a configuration with other
names (or the quick profile, whose telescopes are 4 and 12 m) reports what it can compute.

This module is the machinery (:class:`Claim`, :class:`Inputs`, :func:`verdict`, :func:`table`);
the claims themselves, with the functions that compute their values, are the registry
:data:`lgswfs.stages.claims_registry.CLAIMS`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..variables import variable


class NotComputedError(Exception):
    """An input of a claim is missing; the message is the reason."""


@dataclass(frozen=True)
class Claim:
    """One headline number of the paper.

    Parameters
    ----------
    id : str
        Stable identifier, ``<section>.<what>``.
    section : str
        Where the paper states it.
    statement : str
        The claim, in the paper's words where possible.
    paper : str
        The value as quoted.
    low, high : float
        Interval of agreeing values (the quoted value and its tolerance).
    tolerance : str
        Basis of ``low``/``high``.
    unit : str
        Unit of the value.
    compute : callable
        ``compute(inputs) -> (value, standard error, note)``; raises :class:`NotComputedError`.
    note : str
        Known cause of a difference.
    """

    id: str
    section: str
    statement: str
    paper: str
    low: float
    high: float
    tolerance: str
    unit: str
    compute: Callable[[Inputs], tuple[float, float, str]]
    note: str = ""


class Inputs:
    """The datasets and the config slice a claim reads, with lookups that raise
    :class:`NotComputedError` with the reason."""

    def __init__(
        self,
        cfg: Mapping[str, Any],
        datasets: Mapping[str, xr.Dataset],
        fraction: float | None = None,
    ) -> None:
        self.cfg = cfg
        self.datasets = datasets
        self.fraction = float(cfg["limiting_fractions"][0] if fraction is None else fraction)
        """The limiting-magnitude threshold (fraction of the noise-free SR) claims read at."""

    def limit(self, ds: xr.Dataset, variable: str = "limiting_magnitude", **sel: str) -> float:
        """A limiting magnitude of a prediction or LTAO dataset at :attr:`fraction`."""
        if "threshold" not in ds[variable].dims:
            return float(ds[variable].sel(**sel))
        return float(ds[variable].sel(threshold=self.fraction, **sel))

    def get(self, key: str) -> xr.Dataset:
        """The dataset ``key`` (e.g. ``closed_loop/8m/sh_lgs``)."""
        if key not in self.datasets:
            raise NotComputedError(f"{key} was not computed in this configuration")
        return self.datasets[key]

    def on_telescope(self, key: str, diameter: float) -> xr.Dataset:
        """The dataset ``key``, which must be of a ``diameter`` m telescope (attribute
        ``diameter_m``)."""
        ds = self.get(key)
        if abs(ds.attrs["diameter_m"] - diameter) > 1e-6:
            raise NotComputedError(
                f"{key} is on a {ds.attrs['diameter_m']:g} m telescope, not {diameter:g} m"
            )
        return ds

    def named(self, kind: str, diameter: float) -> str:
        """The name of the configured ``kind`` (``closed_loop``, ``predictions``,
        ``sensitivity``) system on a telescope of ``diameter`` m."""
        for name, d in self.cfg.get(kind, {}).items():
            if abs(d - diameter) < 1e-6:
                return name
        have = ", ".join(f"{n} ({d:g} m)" for n, d in self.cfg.get(kind, {}).items()) or "none"
        raise NotComputedError(
            f"no {diameter:g} m {kind} system in this configuration (configured: {have})"
        )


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
        :func:`lgswfs.config.claims_slice`: names → diameters of the ``sensitivity``,
        ``closed_loop`` and ``predictions`` systems; ``photometry``; ``limiting_fractions`` (each
        claim is computed at each; the verdict uses the first).
    datasets : mapping
        Key → dataset, for whatever this configuration computed: ``ratios``,
        ``sensitivity/{sh,pwfs}/<design>``, ``sensitivity/sh/harmoni``,
        ``sensitivity/sh/harmoni_reference``, ``closed_loop/<system>/<case>``,
        ``fit_alias/<system>``, ``fitting/<system>``, ``noise_propagation``, ``prediction/<system>``,
        ``ltao``, ``asterism/{sh,pwfs}``, ``conclusions``.
    """
    from .claims_registry import CLAIMS  # here, not at the top: the registry imports this module

    fractions = [float(f) for f in cfg["limiting_fractions"]]
    inputs = [Inputs(cfg, datasets, f) for f in fractions]
    rows = []
    at_threshold = []
    for cl in CLAIMS:
        others_values = [_value(cl, i) for i in inputs[1:]]
        try:
            value, sem, detail = cl.compute(inputs[0])
            values = [float(value), *others_values]
            v = verdict(value, sem, cl.low, cl.high)
            others = [
                f"{x:.3g} at SR fraction {f:g}"
                for f, x in zip(fractions[1:], values[1:], strict=True)
                if not np.isclose(x, value, rtol=1e-9, atol=1e-12, equal_nan=True)
            ]
            if others:
                others[0] = (
                    f"{value:.3g} at SR fraction {fractions[0]:g} (the verdict), " + others[0]
                )
            note = "; ".join(
                x for x in (detail, ", ".join(others), cl.note if v == "differs" else "") if x
            )
        except NotComputedError as err:
            value, sem, v, note = np.nan, np.nan, "not computed", str(err)
            values = [np.nan, *others_values]
        at_threshold.append(values)
        lo = hi = np.nan
        study_verdict = ""
        if cl.id in STUDY_ROWS and "conclusions" in datasets and v != "not computed":
            y = datasets["conclusions"][STUDY_ROWS[cl.id]]
            y = (y.sel(threshold=fractions[0]) if "threshold" in y.dims else y).values
            lo, hi = float(np.nanmin(y)), float(np.nanmax(y))
            n_agree = sum(verdict(float(x), 0.0, cl.low, cl.high) == "agrees" for x in y)
            study_verdict = f"agrees in {n_agree} of {y.size} configurations"
        rows.append((cl, value, sem, v, note, lo, hi, study_verdict))
    n = len(rows)

    def col(name, values):
        arr = np.asarray(values, dtype=object if isinstance(values[0], str) else float)
        return variable(name, "claim", arr)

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
            "computed_at_threshold": variable(
                "computed_at_threshold", ("claim", "threshold"), np.array(at_threshold, dtype=float)
            ),
            "unit": col("unit", [r[0].unit for r in rows]),
            "verdict": col("verdict", [r[3] for r in rows]),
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
            "n_claims": n,
            "n_agree": sum(r[3] == "agrees" for r in rows),
            "n_differ": sum(r[3] == "differs" for r in rows),
            "n_reported": sum(r[3] == "reported" for r in rows),
            "n_not_computed": sum(r[3] == "not computed" for r in rows),
        },
    )


def as_dataframe(ds: xr.Dataset) -> Any:
    """The claims table as a pandas DataFrame, one row per claim (the CSV): the value at each
    threshold in a column ``computed_at_<fraction>``."""
    df = ds.drop_vars(["computed_at_threshold", "threshold"]).to_dataframe()
    for t in ds["threshold"].values:
        df[f"computed_at_{t:g}"] = ds["computed_at_threshold"].sel(threshold=t).values
    return df
