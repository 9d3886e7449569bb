"""Suite-wide: writes the fuzz tests' tally (tests/_fuzz.py) when ``FUZZ_COUNTS`` names a file."""
from __future__ import annotations

import json
import os
import time

import _fuzz


def pytest_sessionfinish(session, exitstatus):
    path = os.environ.get("FUZZ_COUNTS")
    if path and _fuzz.TALLY:
        out = {k: dict(v) for k, v in sorted(_fuzz.TALLY.items())}
        out["_profile"] = _fuzz.PROFILE
        out["_exitstatus"] = int(exitstatus)
        out["_finished"] = time.strftime("%Y-%m-%d %H:%M:%S")
        with open(path, "w") as fh:
            json.dump(out, fh, indent=2)
