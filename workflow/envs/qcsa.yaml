# The software environment of every rule (`snakemake --software-deployment-method conda`): Python 3.11, the
# pinned dependencies of pyproject.toml (tests/test_envs.py checks they are the same) and the qcsa package itself,
# installed editable from this repository so the rules' scripts import the checked-out library.
# By hand: conda env create -n qcsa -f workflow/envs/qcsa.yaml
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - pyarrow==26.0.1
      - open3d==0.20.0
      - gtsam==4.3.0
      - small_gicp==1.0.1
      - snakemake==9.27.1
      - torch==2.13.0
      - matplotlib==3.11.2
      - tqdm==4.70.1
      - pydantic==2.14.4
      - PyYAML==6.0.4
      - kiss-icp==1.3.0
      - rosbags==0.11.9
      - networkx==3.6.1
      # The package itself, editable from the repository root (pip resolves paths relative to this file).
      - --editable ../..
