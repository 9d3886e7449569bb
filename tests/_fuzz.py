"""What the fuzz tests share: their hypothesis settings, the hostile values they
draw from, and the tally of outcomes (written by tests/conftest.py).

Quick by default (they run in ``make test``); ``HYPOTHESIS_PROFILE=fuzz-long``
is the long run whose counts docs/reliability.md quotes:

    HYPOTHESIS_PROFILE=fuzz-long FUZZ_COUNTS=fuzz-counts.json python -m pytest -q -k fuzz
"""
from __future__ import annotations

import math
import os
import time
from collections import defaultdict
from contextlib import contextmanager
from datetime import timedelta

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

_COMMON = dict(deadline=timedelta(seconds=10), derandomize=False,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                      HealthCheck.data_too_large, HealthCheck.filter_too_much])
settings.register_profile("fuzz-quick", max_examples=40, **_COMMON)
settings.register_profile("fuzz-long", max_examples=2500, **_COMMON)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "fuzz-quick")
if PROFILE not in ("fuzz-quick", "fuzz-long"):
    PROFILE = "fuzz-quick"
#: The settings of every fuzz test (a hang fails the example's 10 s deadline).
FUZZ = settings.get_profile(PROFILE)
#: An input slower than this counts as a hang (seconds).
HANG_S = 5.0

#: reader → outcome → count, plus the slowest input in seconds.
TALLY: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))


@contextmanager
def outcome(reader: str, clean_errors: tuple[type[BaseException], ...]):
    """Run one fuzz input: an accepted input or one of ``clean_errors`` is counted;
    anything else propagates (the test fails: a traceback); a slow one fails as a hang."""
    t0 = time.perf_counter()
    result = "accepted"
    try:
        yield
    except clean_errors:
        result = "clean error"
    finally:
        dt = time.perf_counter() - t0
        t = TALLY[reader]
        t["slowest_s"] = max(t["slowest_s"], round(dt, 3))
    t[result] += 1
    t["inputs"] += 1
    assert dt < HANG_S, f"{reader}: an input took {dt:.1f} s (a hang)"


#: Values a hostile file puts where any field goes.
HOSTILE_SCALARS = st.one_of(
    st.none(), st.booleans(),
    st.integers(), st.integers(min_value=-(10 ** 40), max_value=10 ** 40), st.sampled_from([0, -1, 1, 2 ** 63, 2 ** 64, 65536, 70000, 10 ** 400]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([math.nan, math.inf, -math.inf, 1e-300, 1e300, -0.0]),
    st.text(max_size=20), st.sampled_from(["", " ", "\n", "1:30", "1e3", "0x1F", "0o17", "yes", "~", "null", "DM-1234\n",
                                            "x" * 20_000, "é" * 100, "\x00", "[", "{", "*a", "&a"]),
)
HOSTILE_VALUES = st.recursive(HOSTILE_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=12)
