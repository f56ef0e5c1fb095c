# `pip install pre-commit && pre-commit install` runs these on each commit. Same tools and versions as
# requirements/lint.txt (tools/lint.sh, run by .ci/run); their settings are in setup.cfg.
repos:
  - repo: https://github.com/PyCQA/flake8
    rev: 7.5.0
    hooks:
      - id: flake8
  - repo: https://github.com/PyCQA/isort
    rev: 5.13.2
    hooks:
      - id: isort
  - repo: https://github.com/google/yapf
    rev: v0.43.0
    hooks:
      - id: yapf
