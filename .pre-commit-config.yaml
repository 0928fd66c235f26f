# pre-commit install: ruff checks (and fixes what it safely can) before each
# commit, with the rules of [tool.ruff] in pyproject.toml; the test suite
# runs the same check (tests/test_lint.py), so CI enforces it either way.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
        args: [--fix]
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: trailing-whitespace
      - id: end-of-file-fixer
      - id: check-toml
      - id: check-yaml
