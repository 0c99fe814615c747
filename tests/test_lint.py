"""The project's conventions, checked inside the test command (the README's test command
and .ci/run are one command, ``python -m pytest``): the workflow formatted by snakefmt,
the Python sources clean for ruff, ``snakemake --lint`` without a lint, and the rules'
conda environment pinning what pyproject.toml pins."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import yaml

from conftest import REPO

BIN = Path(sys.executable).parent


def _tool(name: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / name), *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_the_workflow_is_formatted_by_snakefmt():
    r = _tool("snakefmt", "--check", "--diff", "Snakefile", "workflow/")
    assert r.returncode == 0, ("snakefmt would change the workflow; run "
                               "`.venv/bin/snakefmt Snakefile workflow/`:\n"
                               f"{(r.stdout + r.stderr)[-4000:]}")


def test_the_python_sources_are_clean_for_ruff():
    r = _tool("ruff", "check", ".")
    assert r.returncode == 0, f"ruff check . (fix with --fix where it can):\n{r.stdout[-4000:]}"


def test_snakemake_lint_finds_nothing():
    """Every rule has a log, a conda environment, its folders and values through params
    (no global variable in a shell command), no hard-coded path prefix; rules and
    functions are in separate files (Snakemake's own linter, with its exit status)."""
    r = _tool("snakemake", "--lint", timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"snakemake --lint:\n{out[-6000:]}"
    assert "Lints for" not in out


def test_the_conda_environment_pins_what_pyproject_pins():
    """workflow/envs/pipeline.yaml (the rules' ``conda:``, for --sdm conda) installs exactly
    the package's pinned dependencies, with a Python the package accepts."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    env = yaml.safe_load((REPO / "workflow" / "envs" / "pipeline.yaml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert sorted(pip) == sorted(project["dependencies"])
    python = next(d for d in env["dependencies"] if isinstance(d, str)
                  and d.startswith("python"))
    minor = int(python.split("=")[-1].strip().split(".")[1])
    low, high = (int(p.split(".")[1]) for p in
                 project["requires-python"].replace(">=", "").replace("<", "").split(","))
    assert low <= minor < high, (python, project["requires-python"])

