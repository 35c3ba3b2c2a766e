"""Where the real third-party test data lives: ``$SPLATWEAR_REALDATA``, else ``shared/realdata``
beside the checkout (as on the developers' machines and in CI)."""

from __future__ import annotations

import os
from pathlib import Path

REALDATA = Path(os.environ.get("SPLATWEAR_REALDATA") or Path(__file__).resolve().parents[2] / "shared" / "realdata")
