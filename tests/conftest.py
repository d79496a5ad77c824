"""Shared pytest configuration.

The hypothesis profile ``tofly`` is the default: derandomised (the same examples on every machine and
every run, so a failure in CI reproduces locally), no deadline (a first call pays for imports and
caches), no example database (nothing is written into the tree) and a modest number of examples per
property, so that the property suite (``tests/test_properties_*.py``) stays well under 90 s on two
cores. Choose another profile with ``pytest --hypothesis-profile=NAME``.

The tests mirror the package: ``core/`` (two-point solves, batches, defaults, bounds), ``planner/``
(plan, the NLP, the optimal method, min-snap, the trajectory interface), ``survey/``, ``io/``,
``report/`` and ``cli/``. Beside them: ``reference.py`` (the independent oracle, which never imports
tofly), ``properties.py`` (the property suite's shared pieces) and ``cases.py`` (shared data:
the paper's drone, the pmm tracks), all on pytest's ``pythonpath``. The fixtures below offer the shared
set-ups to tests that take them as arguments; module-level tables (``parametrize``) import ``cases``.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest
from cases import PAPER
from hypothesis import settings
from tofly.survey import zigzag

settings.register_profile("tofly", derandomize=True, deadline=None, database=None, max_examples=50)
settings.load_profile("tofly")

# A run started in the background by a non-interactive shell (``make test &``) inherits SIGINT ignored,
# and Python then installs no KeyboardInterrupt handler: the Ctrl-C tests (tests/core/test_interrupt.py and
# the CLIs' exit code 130) would see no signal at all. Python's own handler here, and so the default
# disposition in the subprocesses they start (a caught signal is reset at exec; an ignored one is not).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def paper() -> dict[str, object]:
    """The paper's drone as keyword arguments: ``accel_max`` 10.5 m/s², gravity (0, 0, −9.8)."""
    return dict(PAPER)


@pytest.fixture(scope="session")
def survey_5x4() -> np.ndarray:
    """The paper's 5 × 4 zig-zag survey (10 m by 8 m cells at 10 m), as ``tofly report`` flies it."""
    return zigzag()
