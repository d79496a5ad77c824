"""``python -m tofly.cli``: the ``tofly`` command."""

from __future__ import annotations

import sys

from . import main

sys.exit(main())
