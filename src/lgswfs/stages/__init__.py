"""Pipeline stages: each turns a config slice (and upstream datasets) into an ``xarray.Dataset``.

The Snakemake rules in ``workflow/rules/`` are thin wrappers around these functions.
"""
