# conda route: conda env create -f environment.yml && conda activate navlab
# Kept in sync with pyproject.toml by tests/test_environment_sync.py (same packages, same floors).
name: navlab
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - numpy>=1.26
  - scipy>=1.11
  - pandas>=2.1
  - matplotlib-base>=3.8
  - gymnasium>=1.0
  - stable-baselines3>=2.4
  - pytorch>=2.3
  - pymunk>=6.6
  - scikit-learn>=1.4
  - scikit-image>=0.22
  - joblib>=1.3
  - tqdm>=4.66
  - ipywidgets>=8.1
  - jupyterlab>=4.1
  - numba>=0.60
  - pytest>=8.0
  - pytest-timeout>=2.3
  - pytest-xdist>=3.5
  - nbformat>=5.9
  - papermill>=2.5
  - pytest-benchmark>=4.0
  - pyyaml>=6.0
  - pip:
      - nbmake>=1.5
      - playwright>=1.40
      - -e .
