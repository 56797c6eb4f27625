# pre-commit hooks (pip install pre-commit && pre-commit install): ruff's lint and formatter with the
# settings of pyproject.toml ([tool.ruff]). Keep rev equal to the ruff version the Makefile installs.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff-check
      - id: ruff-format
