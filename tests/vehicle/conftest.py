"""The vehicle tests import their helpers (``rav4_bus``) from this directory."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
