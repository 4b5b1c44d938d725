# Conda environment mirroring the pip pins of pyproject.toml.
# conda env create -f envs/qcsa.yaml && conda activate qcsa && pip install -e . --no-deps
name: qcsa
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
      - pytest==9.2.0
      - pytest-xdist==3.9.0
      - hypothesis==6.173.2
      - evo==1.38.1
      - threadpoolctl==3.8.0
      - ruff==0.17.7
      - snakefmt==2.1.0
      - snakemake-executor-plugin-cluster-generic==1.0.9
