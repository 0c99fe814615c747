# The software of every rule (their `conda:` directive), for `snakemake --sdm conda`:
# Python and pip from conda-forge, then exactly the pins of pyproject.toml's
# dependencies (tests/test_lint.py checks that the two lists agree). The rules run
# `python -m pipeline` from the repository's root, which imports the package from there.
# Without --sdm conda (the README's run) the rules use the environment Snakemake runs in.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python =3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - pyarrow==26.0.1
      - xarray==2026.9.0
      - h5netcdf==1.8.3
      - h5py==3.16.0
      - snakemake==9.27.1
      - snakemake-executor-plugin-slurm==2.8.0
      - rerun-sdk==0.41.0
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - matplotlib==3.11.2
      - pygments==2.21.0
      - numba==0.68.1
      - control==0.10.2
