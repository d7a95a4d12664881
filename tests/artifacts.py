"""Where tests write the files that the repository also keeps: the viewer's screenshots
(docs/screenshots/*.png) and the model-gap timing (tests/data/gap/timing.json).

A test run leaves the tracked copies alone and writes to a temporary folder
(``$TMPDIR/mountopt-test-artifacts/``, kept for a look after the run). To regenerate the
tracked files, run the tests that write them with ``MOUNTOPT_REGENERATE=1``: the
screenshots with ``python3 tasks.py screenshots`` (docs/viewer.md), the timing with::

    MOUNTOPT_REGENERATE=1 python3 tasks.py test tests/test_gap_workflow.py
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REGENERATE = os.environ.get("MOUNTOPT_REGENERATE", "") not in ("", "0", "false", "no")
SCRATCH = Path(tempfile.gettempdir()) / "mountopt-test-artifacts"


def artifact_dir(relative: str) -> Path:
    """``ROOT/relative`` when regenerating, else the same path under the scratch folder."""
    path = ROOT / relative if REGENERATE else SCRATCH / relative
    path.mkdir(parents=True, exist_ok=True)
    return path
