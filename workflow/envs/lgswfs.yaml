# Environment for `snakemake --use-conda` (the README's venv set-up is the tested route).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy
  - scipy
  - xarray
  - netcdf4
  - matplotlib
  - tqdm
  - pyyaml
  - jsonschema
  - threadpoolctl
  - pip
  - pip:
      - -e ../..
