"""The lint gate: ruff (configured in ruff.toml) passes on the whole tree, as in `make lint`."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MISSING = 'ruff is not installed in this Python environment; `make test` installs it'


def ruff() -> list[str]:
    """The ruff command of this interpreter's environment; skip (fail under CI) without one."""
    exe = Path(sys.executable).parent / ('ruff.exe' if os.name == 'nt' else 'ruff')
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    if importlib.util.find_spec('ruff') is not None:
        return [sys.executable, '-m', 'ruff']
    if os.environ.get('CI'):
        pytest.fail(MISSING)
    pytest.skip(MISSING)


def run_ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*ruff(), *args], cwd=REPO, capture_output=True, text=True, timeout=300)


def test_the_code_passes_ruff_check_at_99_columns():
    r = run_ruff('check', '.')
    assert r.returncode == 0, f'`ruff check .` failed:\n{r.stdout}{r.stderr}'


def test_the_code_is_formatted_as_ruff_format_leaves_it():
    r = run_ruff('format', '--check', '.')
    assert r.returncode == 0, (
        f'`ruff format --check .` failed (run `ruff format .`):\n{r.stdout}{r.stderr}'
    )
