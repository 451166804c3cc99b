"""Shared fixtures: the repository, the command-line program the module is compared with."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"


@pytest.fixture(scope="session")
def lithos_bin():
    """The `lithos` program: $LITHOS_BIN, else the workspace's release build (built here if
    missing)."""
    path = os.environ.get("LITHOS_BIN")
    if path:
        return path
    path = REPO / "target" / "release" / "lithos"
    if not path.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-p", "lithos-cli"], cwd=REPO, check=True
        )
    return str(path)


@pytest.fixture
def cli(lithos_bin):
    """Runs `lithos run CASE --out OUT` and returns its exit code."""

    def run(case_path, out, *extra):
        r = subprocess.run(
            [lithos_bin, "run", str(case_path), "--out", str(out), "--quiet", *extra],
            capture_output=True,
            text=True,
        )
        return r.returncode

    return run
