"""Shared pytest configuration.

The hypothesis profile ``tofly`` is the default: derandomised (the same examples on every machine and
every run, so a failure in CI reproduces locally), no deadline (a first call pays for imports and
caches), no example database (nothing is written into the tree) and a modest number of examples per
property, so that the property suite (``tests/test_properties_*.py``) stays well under 90 s on two
cores. Choose another profile with ``pytest --hypothesis-profile=NAME``.
"""

from __future__ import annotations

from hypothesis import settings

settings.register_profile("tofly", derandomize=True, deadline=None, database=None, max_examples=50)
settings.load_profile("tofly")
