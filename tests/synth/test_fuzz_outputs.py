"""Fuzz of the output rule (docs/reliability.md, "Outputs"): whatever is at the target —
nothing, a user's files, a previous output of any kind (changed since or not, with a
user's file added, with a nested output), a file, a symbolic link — and whatever the
write (any kind, colliding names, ``--overwrite``, an error inside it), a write either
lands whole or is refused with :class:`OutputError`, and:

* **data lost 0**: every file the tool did not write is still there, byte for byte;
* **partial outputs 0**: no ``.partial-*`` directory or lock is left anywhere;
* a refused or failed write leaves the target exactly as it was.

The tally (tests/_fuzz.py) counts the cases; docs/reliability.md quotes a long run.
"""
from __future__ import annotations

import os
from pathlib import Path

from _fuzz import FUZZ, TALLY, outcome
from hypothesis import given
from hypothesis import strategies as st

from synth.outputs import KINDS, MANIFEST, OutputDir, OutputError

NAMES = st.sampled_from(["run.json", "video.mp4", "ground_truth.jsonl", "tracks.jsonl", "metrics.json",
                         "notes.txt", "masks/000000.png", "tracks/kalman2d/tracks.jsonl", "a/b/c.txt",
                         MANIFEST, ".hidden", ".x.partial-1-0000abcd"])
FILES = st.dictionaries(NAMES, st.binary(max_size=16), max_size=5)
SETUPS = st.sampled_from(["missing", "empty dir", "user dir", "previous output", "previous output + user file",
                          "previous output changed since", "previous output + nested output", "a file",
                          "symlink to a dir", "dangling symlink", "stale partial of a dead writer"])


class Planted(Exception):
    """An error raised inside the write (a failure half-way)."""


def _write(target: Path, kind: str, files: dict[str, bytes], overwrite: bool = False, fail: bool = False) -> None:
    with OutputDir(target, kind, overwrite=overwrite, planned=sorted({f.split("/")[0] + ("/" if "/" in f else "")
                                                                       for f in files})) as tmp:
        for rel, data in files.items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_bytes(data)
            if fail:
                raise Planted(rel)


def _snapshot(root: Path) -> dict[str, bytes]:
    """Every file and link under ``root`` (hidden ones and the manifest included) → its bytes (a link: its target)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames + [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            out[rel] = ("-> " + os.readlink(p)).encode() if p.is_symlink() else p.read_bytes()
    return out


def _setup(root: Path, setup: str, user: dict[str, bytes], kind: str) -> tuple[Path, dict[str, bytes]]:
    """Make the situation; returns the target and the user's files (path under ``root`` → bytes)."""
    target = root / "out"
    mine = {k: v for k, v in user.items() if k != MANIFEST and ".partial-" not in k}
    if setup == "missing":
        return target, {}
    if setup == "a file":
        target.write_bytes(b"the user's file")
        return target, {"out": b"the user's file"}
    if setup == "dangling symlink":
        target.symlink_to(root / "nowhere")
        return target, {}
    if setup == "symlink to a dir":
        real = root / "real"
        real.mkdir()
        target.symlink_to(real)
        for rel, data in mine.items():
            (real / rel).parent.mkdir(parents=True, exist_ok=True)
            (real / rel).write_bytes(data)
        return target, {f"real/{k}": v for k, v in mine.items()}
    target.mkdir()
    if setup == "empty dir":
        return target, {}
    if setup == "user dir":
        placed = user  # a user's own manifest.json or partial-looking name included
    elif setup == "stale partial of a dead writer":
        # a leftover the tool made (lock file free): removing it is allowed, so it is not the user's
        (root / ".out.partial-999999-0000abcd").mkdir()
        (root / ".out.partial-999999-0000abcd" / "half").write_bytes(b"x")
        (root / ".out.partial-999999-0000abcd.lock").write_bytes(b"999999\n")
        placed = {}
    else:
        _write(target, kind, {"run.json": b"{}", "masks/000000.png": b"m"})
        placed = {}
        if setup == "previous output + user file":
            placed = mine
        elif setup == "previous output changed since":
            (target / "run.json").write_bytes(b"{ edited by the user }")
            return target, {"out/run.json": b"{ edited by the user }"}
        elif setup == "previous output + nested output":
            _write(target / "tracks" / "m", "tracker-tracks", {"tracks.jsonl": b"{}\n"})
            return target, {}
    users = {}
    for rel, data in placed.items():
        p = target / rel
        if os.path.lexists(p) or any(q.is_file() for q in p.parents):  # the tool's file, or under one
            continue
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
        users[f"out/{rel}"] = data
    return target, users


@FUZZ
@given(setup=SETUPS, user=FILES, kind=st.sampled_from(sorted(KINDS)), files=FILES, overwrite=st.booleans(),
       fail=st.booleans())
def test_fuzz_outputs_never_lose_a_file_or_leave_a_partial(tmp_path_factory, setup, user, kind, files, overwrite,
                                                          fail):
    root = tmp_path_factory.mktemp("out")
    target, users = _setup(root, setup, user, kind)
    if setup == "previous output changed since" and overwrite:
        users = {}  # --overwrite replaces the tool's own files even when edited since (docs/reliability.md)
    files = {k: v for k, v in files.items() if k != MANIFEST and ".partial-" not in k} or {"run.json": b"{}"}
    before = _snapshot(root)
    with outcome("output directories", (OutputError, Planted)):
        try:
            _write(target, kind, files, overwrite=overwrite, fail=fail)
            landed = True
        except (OutputError, Planted):
            landed = False
            raise
        finally:
            after = _snapshot(root)
            lost = [k for k, v in users.items() if after.get(k) != v]
            partials = [k for k in after if k not in before and any(".partial-" in c for c in k.split("/"))]
            t = TALLY["output directories"]
            t["data lost"] += bool(lost)
            t["partial outputs"] += bool(partials)
            assert not lost, f"{setup}: the user's files {lost} were lost or changed"
            assert not partials, f"{setup}: partial outputs left: {partials}"
    if landed:
        real = Path(os.path.realpath(target))
        for rel, data in files.items():
            assert (real / rel).read_bytes() == data, f"{setup}: {rel} was not written"
    else:
        stale = {k for k in before if k.startswith(".out.partial-999999")}
        assert {k: v for k, v in after.items()} == {k: v for k, v in before.items() if k not in stale}, \
            f"{setup}: a refused write changed the target"
