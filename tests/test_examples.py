"""Every ``examples/*.py`` runs, succeeds, is quiet on stderr and writes nothing outside its temp dir.

Each example asserts what it shows (``examples/README.md``), so a zero exit code means its checks
passed. The scripts run in a subprocess with this interpreter, from an empty working directory and
with ``TMPDIR`` pointed into this test's own temporary directory, so that a file written anywhere but
a temporary directory, or a temporary directory left behind, is caught.

stderr must be empty. The only lines tolerated are Python warnings (``<file>:<line>: SomeWarning:``
and the source line that follows) of a category listed in ``TOLERATED_WARNINGS``; there are none
today, so any warning from an example fails the test until it is understood and listed here with its
reason.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))

#: Warning categories an example may print on stderr, each with the reason it is harmless. Empty today.
TOLERATED_WARNINGS: dict[str, str] = {}

#: A generous bound on one example's wall time, s; each takes about a second (examples/README.md).
TIMEOUT_S = 120

_WARNING_LINE = re.compile(r"^\S.*:\d+: (\w+Warning): ")


def unexplained_stderr(stderr: str) -> list[str]:
    """The lines of ``stderr`` that are not a tolerated warning or the source line printed after it."""
    out, after_warning = [], False
    for line in stderr.splitlines():
        m = _WARNING_LINE.match(line)
        if m and m.group(1) in TOLERATED_WARNINGS:
            after_warning = True
            continue
        if after_warning and line.startswith("  "):
            after_warning = False
            continue
        after_warning = False
        out.append(line)
    return out


def test_there_are_examples() -> None:
    assert len(EXAMPLES) >= 5, EXAMPLES


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script: Path, tmp_path: Path) -> None:
    cwd, tmp = tmp_path / "cwd", tmp_path / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), MPLBACKEND="Agg")
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT_S)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, (
        f"{script.name} exited {proc.returncode} after {elapsed:.1f} s:\n{proc.stderr}"
    )
    assert not unexplained_stderr(proc.stderr), f"{script.name} wrote to stderr:\n{proc.stderr}"
    assert proc.stdout.strip(), f"{script.name} printed nothing"
    assert not list(cwd.iterdir()), f"{script.name} wrote into its working directory: {list(cwd.iterdir())}"
    left = list(tmp.iterdir())
    assert not left, f"{script.name} left files in its temporary directory: {left}"


def test_unexplained_stderr_filters_only_listed_warnings(monkeypatch: pytest.MonkeyPatch) -> None:
    text = "x.py:3: DeprecationWarning: old\n  call()\nTraceback (most recent call last):\n"
    assert unexplained_stderr(text) == text.splitlines()
    monkeypatch.setitem(TOLERATED_WARNINGS, "DeprecationWarning", "test")
    assert unexplained_stderr(text) == ["Traceback (most recent call last):"]
