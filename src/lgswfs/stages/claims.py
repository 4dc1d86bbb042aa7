"""The claims table: every headline number of the paper next to the value the pipeline computed.

Each :class:`Claim` quotes the paper (abstract, §2.1–2.3, §3.1–3.3, conclusions, App. C), states
the interval of values that agree with it (the quoted value widened by a tolerance whose basis is
written in the row), and computes its value from the pipeline's datasets. The verdict is

- ``agrees`` when the computed value, widened by 3 of its standard errors (E2E quantities only),
  meets the interval;
- ``differs`` otherwise (the row's note gives the known cause);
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

    def __init__(self, cfg: Mapping[str, Any], datasets: Mapping[str, xr.Dataset]) -> None:
        self.cfg = cfg
        self.datasets = datasets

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
        for name, d in self.cfg[kind].items():
            if abs(d - diameter) < 1e-6:
                return name
        have = ", ".join(f"{n} ({d:g} m)" for n, d in self.cfg[kind].items()) or "none"
        raise NotComputedError(
            f"no {diameter:g} m {kind} system in this configuration (configured: {have})"
        )


STUDY_ROWS = {
    "abstract.scao_40m_pwfs_minus_sh": "scao_pwfs_minus_sh",
    "abstract.ltao_sh_minus_pwfs": "ltao_sh_minus_pwfs",
}
"""Claims whose spread over the conclusions study is reported (claim id → study variable)."""


def verdict(value: float, sem: float, low: float, high: float) -> str:
    """``agrees`` if [value − 3 sem, value + 3 sem] meets [low, high], else ``differs``."""
    if not np.isfinite(value):
        return "differs"
    return "agrees" if value + 3 * sem >= low and value - 3 * sem <= high else "differs"


def table(cfg: Mapping[str, Any], datasets: Mapping[str, xr.Dataset]) -> xr.Dataset:
    """The claims table as a dataset with one row per claim of
    :data:`lgswfs.stages.claims_registry.CLAIMS`, in its order.

    Parameters
    ----------
    cfg : mapping
        :func:`lgswfs.config.claims_slice`: names → diameters of the ``sensitivity``,
        ``closed_loop`` and ``predictions`` systems; ``photometry``; ``limiting_fraction``.
    datasets : mapping
        Key → dataset, for whatever this configuration computed: ``ratios``,
        ``sensitivity/{sh,pwfs}/<design>``, ``sensitivity/sh/harmoni``,
        ``sensitivity/sh/harmoni_reference``, ``closed_loop/<system>/<case>``,
        ``fit_alias/<system>``, ``fitting/<system>``, ``noise_propagation``, ``prediction/<system>``,
        ``ltao``, ``asterism/{sh,pwfs}``, ``conclusions``.
    """
    from .claims_registry import CLAIMS  # here, not at the top: the registry imports this module

    inp = Inputs(cfg, datasets)
    rows = []
    for cl in CLAIMS:
        try:
            value, sem, detail = cl.compute(inp)
            v = verdict(value, sem, cl.low, cl.high)
            note = "; ".join(x for x in (detail, cl.note if v == "differs" else "") if x)
        except NotComputedError as err:
            value, sem, v, note = np.nan, np.nan, "not computed", str(err)
        lo = hi = np.nan
        study_verdict = ""
        if cl.id in STUDY_ROWS and "conclusions" in datasets and v != "not computed":
            y = datasets["conclusions"][STUDY_ROWS[cl.id]].values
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
            "unit": col("unit", [r[0].unit for r in rows]),
            "verdict": col("verdict", [r[3] for r in rows]),
            "note": col("note", [r[4] for r in rows]),
            "study_low": col("study_low", [r[5] for r in rows]),
            "study_high": col("study_high", [r[6] for r in rows]),
            "study_verdict": col("study_verdict", [r[7] for r in rows]),
        },
        coords={
            "claim": variable("claim", "claim", np.array([r[0].id for r in rows], dtype=object)),
        },
        attrs={
            "n_claims": n,
            "n_agree": sum(r[3] == "agrees" for r in rows),
            "n_differ": sum(r[3] == "differs" for r in rows),
            "n_not_computed": sum(r[3] == "not computed" for r in rows),
        },
    )
