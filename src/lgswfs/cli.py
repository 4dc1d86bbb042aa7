"""Command line of lgswfs.

``lgswfs inspect FILE...`` prints a readable summary of datasets; ``lgswfs claims [FILE]`` prints
the claims table (``results/claims.nc``) as aligned text. A file that cannot be read is reported
on one line of stderr (``lgswfs inspect: FILE: no such file``) and the exit code is 1; a usage
error exits with 2, as argparse does.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from .pipeline.datasets import describe, open_dataset

AGREES = "agrees"
"""The verdict of a claim that agrees with the paper (:func:`lgswfs.stages.claims.verdict`);
the others are ``differs`` and ``not computed``."""

CLAIMS_VARIABLES = ("paper_value", "computed", "computed_sem", "unit", "verdict")
"""Variables of the claims dataset (:func:`lgswfs.stages.claims.table`) the table prints, beside
its ``claim`` coordinate."""


class DatasetError(Exception):
    """A file that cannot be read as the dataset asked for; the message names the problem."""


@contextlib.contextmanager
def reading(path: str | os.PathLike) -> Iterator[None]:
    """Turn the errors of reading ``path`` as NetCDF into a :class:`DatasetError` with a one-line
    message: ``no such file``, ``is a directory``, ``permission denied``, ``not a NetCDF file (…)``."""
    if Path(path).is_dir():
        raise DatasetError("is a directory")
    try:
        yield
    except FileNotFoundError:
        raise DatasetError("no such file") from None
    except PermissionError:
        raise DatasetError("permission denied") from None
    except OSError as err:  # the netCDF library: "[Errno -51] NetCDF: Unknown file format"
        raise DatasetError(f"not a NetCDF file ({err.strerror or err})") from None
    except ValueError as err:  # xarray could not decode it
        raise DatasetError(f"not readable as a dataset ({err})") from None


def _value(value: float, sem: float, unit: str) -> str:
    """``value ± sem unit``; the ± only for a positive standard error (E2E values), "—" for NaN."""
    if not math.isfinite(value):
        return "—"
    text = f"{value:.4g}"
    if math.isfinite(sem) and sem > 0:
        text += f" ± {sem:.2g}"
    return text if unit in ("", "1") else f"{text} {unit}"


def claims_rows(ds: xr.Dataset, differs: bool = False) -> list[tuple[str, str, str, str]]:
    """The rows of a claims dataset: (claim, paper value, computed ± sem, verdict); the value
    with the linear noise model beside the computed one where they differ.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset of :func:`lgswfs.stages.claims.table` (dimension ``claim``).
    differs : bool
        Only the rows whose verdict is not :data:`AGREES` (``differs`` and ``not computed``).

    Raises
    ------
    DatasetError
        If ``ds`` lacks the ``claim`` dimension or a variable of :data:`CLAIMS_VARIABLES`.
    """
    missing = [v for v in ("claim", *CLAIMS_VARIABLES) if v not in ds.variables]
    if missing or "claim" not in ds.dims:
        raise DatasetError(f"not a claims table (no {', '.join(missing or ['claim dimension'])})")
    rows = []
    linear = ds["computed_linear"].values if "computed_linear" in ds else ds["computed"].values
    for (cid, paper, value, sem, unit, verdict), lin in zip(
        zip(ds["claim"].values, *(ds[v].values for v in CLAIMS_VARIABLES), strict=True),
        linear,
        strict=True,
    ):
        if differs and verdict == AGREES:
            continue
        text = _value(float(value), float(sem), str(unit))
        if np.isfinite(lin) and not np.isclose(lin, value, rtol=1e-9, atol=1e-12):
            text += f" (linear model {lin:.4g})"
        rows.append((str(cid), str(paper), text, str(verdict)))
    return rows


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Left-aligned columns separated by two spaces, under ``header``."""
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
        for r in [header, *rows]
    )


def claims_text(ds: xr.Dataset, differs: bool = False) -> str:
    """The claims table as aligned text, with the count of each verdict."""
    rows = claims_rows(ds, differs)
    verdicts = [str(v) for v in ds["verdict"].values]
    counts = ", ".join(f"{v}: {verdicts.count(v)}" for v in sorted(set(verdicts)))
    table = format_table(("claim", "paper", "computed", "verdict"), rows)
    shown = f"{len(rows)} shown of " if differs else ""
    return f"{table}\n\n{shown}{len(verdicts)} claims — {counts}"


def _inspect(files: Sequence[str], error: Callable[[str, DatasetError], None]) -> int:
    status, printed = 0, False
    for f in files:
        try:
            with reading(f):
                text = describe(f)
        except DatasetError as err:
            error(f, err)
            status = 1
            continue
        if printed:
            print()
        print(text, flush=True)
        printed = True
    return status


def _claims(path: str, differs: bool, error: Callable[[str, DatasetError], None]) -> int:
    try:
        with reading(path):
            ds = open_dataset(path)
        text = claims_text(ds, differs)
    except DatasetError as err:
        error(path, err)
        return 1
    print(text, flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lgswfs`` command (``argv``: the arguments, default ``sys.argv[1:]``);
    returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="lgswfs", description="Inspect the datasets lgswfs writes."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p_inspect = sub.add_parser("inspect", help="summarise NetCDF datasets written by lgswfs")
    p_inspect.add_argument("files", nargs="+", help="NetCDF files")
    p_claims = sub.add_parser("claims", help="print the claims table as text")
    p_claims.add_argument(
        "path", nargs="?", default="results/claims.nc", help="claims dataset (%(default)s)"
    )
    p_claims.add_argument(
        "--differs",
        action="store_true",
        help=f"only the claims whose verdict is not '{AGREES}' (differs, reported, not computed)",
    )
    args = parser.parse_args(argv)

    def error(path: str, err: DatasetError) -> None:
        message = " ".join(str(err).split())  # one line
        print(f"lgswfs {args.command}: {path}: {message}", file=sys.stderr, flush=True)

    try:
        if args.command == "inspect":
            return _inspect(args.files, error)
        return _claims(args.path, args.differs, error)
    except BrokenPipeError:  # `lgswfs inspect FILE | head`: the reader has what it wanted
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0


if __name__ == "__main__":
    sys.exit(main())
