"""What a claim is and what it reads: :class:`Claim` (one headline number of the paper, its
interval and the function that computes it), :class:`Inputs` (the datasets and config slice the
functions read) and :class:`NotComputedError`. The registry (:mod:`.claims_registry`) is a list
of claims; the table and its verdicts are :mod:`.claims`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import xarray as xr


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


NOISE_MODELS = ("residual", "linear")
"""The noise models a claim is computed with: the default (the verdict's) first."""


class Inputs:
    """The datasets and the config slice a claim reads, with lookups that raise
    :class:`NotComputedError` with the reason."""

    def __init__(
        self,
        cfg: Mapping[str, Any],
        datasets: Mapping[str, xr.Dataset],
        fraction: float | None = None,
        noise_model: str = "residual",
    ) -> None:
        self.cfg = cfg
        self.datasets = datasets
        self.fraction = float(cfg["limiting_fractions"][0] if fraction is None else fraction)
        """The limiting-magnitude threshold (fraction of the noise-free SR) claims read at."""
        if noise_model not in NOISE_MODELS:
            raise ValueError(f"noise_model must be one of {NOISE_MODELS}, got {noise_model!r}")
        self.noise_model = noise_model
        """The noise model of the limiting magnitudes :meth:`limit` reads."""

    def limit(
        self,
        ds: xr.Dataset,
        variable: str = "limiting_magnitude",
        noise_model: str | None = None,
        **sel: str,
    ) -> float:
        """A limiting magnitude of a prediction or LTAO dataset at :attr:`fraction`: with the
        residual noise model (``<variable>_residual_noise``) where the dataset has it and the
        noise model (``noise_model``, default :attr:`noise_model`) is ``residual``, else the
        linear model's."""
        model = self.noise_model if noise_model is None else noise_model
        if model == "residual" and f"{variable}_residual_noise" in ds:
            variable = f"{variable}_residual_noise"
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
