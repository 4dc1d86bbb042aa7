"""Command line: ``lgswfs inspect FILE...`` prints a readable summary of datasets."""

from __future__ import annotations

import argparse
import os
import sys

from .datasets import describe


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lgswfs`` command."""
    parser = argparse.ArgumentParser(prog="lgswfs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_inspect = sub.add_parser("inspect", help="summarise NetCDF datasets written by lgswfs")
    p_inspect.add_argument("files", nargs="+", help="NetCDF files")
    args = parser.parse_args(argv)
    if args.command == "inspect":
        try:
            for i, f in enumerate(args.files):
                if i:
                    print()
                print(describe(f), flush=True)
        except BrokenPipeError:  # `lgswfs inspect FILE | head`: the reader has what it wanted
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115
    return 0


if __name__ == "__main__":
    sys.exit(main())
