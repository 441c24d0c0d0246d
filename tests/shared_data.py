"""Where the tests find the shared measured data (not in the repository): the folder named by
the environment variable ``WINDMILL_SHARED_DATA``, by default ``../shared/data`` from the
repository root. A test that needs a missing file fails with its path; it never skips."""
from __future__ import annotations

import os
from pathlib import Path

#: the repository root (this file is tests/shared_data.py)
REPO_ROOT = Path(__file__).resolve().parents[1]
#: environment variable naming the shared data folder
SHARED_DATA_ENV = "WINDMILL_SHARED_DATA"


def shared_data(*parts) -> Path:
    """``$WINDMILL_SHARED_DATA/<parts>``, default ``<repository root>/../shared/data/<parts>``."""
    root = os.environ.get(SHARED_DATA_ENV) or REPO_ROOT.parent / "shared" / "data"
    return Path(root).joinpath(*parts)
