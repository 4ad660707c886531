"""Keep test artifacts (frames, screenshots) where a person can look at them.

Files go under pytest's ``tmp_path``; if ``USVHUNT_ARTIFACTS`` names a directory they are
also copied there.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path


def keep(path: Path) -> Path:
    """Copy ``path`` into ``$USVHUNT_ARTIFACTS`` if set; return where it can be viewed."""
    target = os.environ.get("USVHUNT_ARTIFACTS")
    if not target:
        return path
    Path(target).mkdir(parents=True, exist_ok=True)
    return Path(shutil.copy2(path, Path(target) / path.name))
