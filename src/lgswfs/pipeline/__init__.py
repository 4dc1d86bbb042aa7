"""Pipeline machinery around the stages (imports nothing by itself; import the module):

- :mod:`.config` — schema validation, cross-key checks, variants, each rule's config slice.
- :mod:`.datasets` — the one place that writes NetCDF; provenance, reading, summaries.
- :mod:`.variables` — the catalogue of dataset variables: name, units, long_name.
- :mod:`.runtime` — what a script needs around a stage: logging, threads, SIGTERM.
- :mod:`.paper` — numbers the paper reports, set beside the pipeline's results.
- :mod:`.scheduler` — a fix for Snakemake's scheduler waking itself ever more often in a run.
"""
