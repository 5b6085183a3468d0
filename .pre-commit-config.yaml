# pre-commit install   # then every commit runs what CI checks (.ci/run)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.15.0
    hooks:
      - id: ruff
      - id: ruff-format
  - repo: local
    hooks:
      # the project's own environment, so that numpy's and scipy's types are the installed ones
      - id: mypy
        name: mypy (src/)
        entry: python -m mypy
        args: [src/cinav]
        language: system
        types: [python]
        pass_filenames: false
