"""Output directories: written atomically, marked by a manifest, never deleting
what the tool did not write.

Every output of both packages — a synth run, tracker tracks, metrics, a bench
report — is written through :class:`OutputDir`: into a hidden partial directory,
then committed into place when complete.  The committed directory holds
``manifest.json``, listing by *kind* every file the tool wrote there (path →
size) and the directories it made.  The rule (docs/reliability.md, "Outputs:
nothing lost, atomic"):

* A missing target is created by one rename: it appears complete or not at all.
* An existing target is written into only when it is empty, or it is this
  tool's output (it has a manifest) holding nothing but the files the manifest
  lists and nested outputs (directories with their own manifest, such as
  ``RUN/tracks/METHOD``).  Then the files of the kind being written replace that
  kind's previous files (unless one was changed since: its size differs); the
  other kinds' files and the nested outputs are kept.
* ``overwrite=True`` lifts the "holds nothing else" and "changed since" checks:
  the tool's own previous files of that kind are replaced, every other file is
  kept.  Without a manifest that means only adding files.
* An output of a few files added to a directory that belongs to something else
  (``beside_others``: metrics written into a tracks directory) is not blocked by
  the other files there; replacing its own previous files follows the rules above.
* A file or directory the new output needs that is already there and is not the
  tool's (a user's file, or another kind's) is always refused.
* Refusals raise :class:`OutputError` before any work, naming the path, what is
  there, and what to do; nothing is changed.

A partial directory is named ``.NAME.partial-PID-XXXXXXXX`` beside a missing
target, or ``.partial-PID-XXXXXXXX`` inside an existing one, with a ``.lock``
file the writer holds (``flock``) until it is done.  A partial whose lock is free
was left by a killed process (SIGKILL, power loss) and is removed by the next
write to the same output; one still locked means another process is writing
there, and the write is refused.

Replacing files inside an existing directory is not a single rename: the
manifest first marks the kind incomplete (listing old and new files), then the
files are moved in, then the manifest is completed — signals are deferred for
those few renames (:func:`synth.interrupts.deferred`), and after a SIGKILL in
between, the next write of that kind recognises the incomplete files as its own.
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import shutil
import stat
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from . import __version__, interrupts

__all__ = ["OutputError", "OutputDir", "Manifest", "ManifestEntry", "read_manifest", "MANIFEST", "KINDS"]

#: The file that marks a directory as this tool's output.
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "traffic-synth outputs manifest 1"
#: Output kind → the command that writes it (named in messages).
KINDS = {
    "synth-run": "synth render",
    "tracker-tracks": "tracker run",
    "tracker-detections": "tracker detect",
    "tracker-metrics": "tracker eval",
    "tracker-bench": "tracker bench",
    "tracker-plates": "tracker plates",
}
_PARTIAL = r"\.partial-(?P<pid>\d+)-[0-9a-f]{8}"
#: How many offending paths a message names.
_SHOW = 3


class OutputError(RuntimeError):
    """The output cannot be written where asked; the message names the path, what
    is there and what to do.  Nothing was changed."""


@dataclass(frozen=True)
class ManifestEntry:
    """The files one kind of output wrote into a directory.

    ``files`` maps a relative path (``/``-separated) to its size in bytes, or to
    None while the kind is incomplete (being replaced); ``dirs`` the directories
    it created.
    """

    kind: str
    complete: bool
    written_by: str
    files: dict[str, int | None] = field(default_factory=dict)
    dirs: tuple[str, ...] = ()

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind: expected one of {', '.join(KINDS)}, found {self.kind!r}")

    def to_json_dict(self) -> dict:
        return {"complete": self.complete, "written_by": self.written_by, "dirs": list(self.dirs),
                "files": dict(sorted(self.files.items()))}


#: A directory's manifest: kind → entry.
Manifest = dict


def _manifest_error(path: Path, expected: str, found) -> OutputError:
    text = repr(found)
    text = text if len(text) <= 60 else text[:57] + "..."
    return OutputError(f"{path}: not a manifest of this tool ({expected} expected, found {text}); refusing to "
                       "write into that directory, nothing was changed")


def read_manifest(directory: Path) -> Manifest | None:
    """The manifest of ``directory`` (kind → :class:`ManifestEntry`), None when it has
    none; a ``manifest.json`` that is not ours raises :class:`OutputError`."""
    path = Path(directory) / MANIFEST
    if not os.path.lexists(path):
        return None
    if not path.is_file() or path.is_symlink():
        raise _manifest_error(path, "a regular file", "something else")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise _manifest_error(path, "JSON", type(exc).__name__) from None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        raise _manifest_error(path, f"'format': {MANIFEST_FORMAT!r}", data.get("format") if isinstance(data, dict)
                              else data)
    outputs = data.get("outputs")
    if not isinstance(outputs, dict):
        raise _manifest_error(path, "'outputs': an object", outputs)
    manifest: Manifest = {}
    for kind, e in outputs.items():
        ok = (kind in KINDS and isinstance(e, dict) and isinstance(e.get("files"), dict)
              and isinstance(e.get("dirs", []), list) and isinstance(e.get("complete"), bool)
              and all(isinstance(p, str) and (s is None or type(s) is int) for p, s in e["files"].items())
              and all(isinstance(d, str) for d in e.get("dirs", [])))
        if not ok:
            raise _manifest_error(path, f"'outputs.{kind}': an entry of a known kind", e)
        manifest[kind] = ManifestEntry(kind, e["complete"], str(e.get("written_by", "")), dict(e["files"]),
                                       tuple(e.get("dirs", [])))
    return manifest


def _write_manifest(directory: Path, manifest: Manifest, scratch: Path) -> None:
    """Write ``directory/manifest.json`` atomically (staged in ``scratch``, same filesystem)."""
    data = {"format": MANIFEST_FORMAT, "outputs": {k: manifest[k].to_json_dict() for k in sorted(manifest)}}
    tmp = scratch / f".{MANIFEST}.{uuid.uuid4().hex[:8]}"
    tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, directory / MANIFEST)


def _tree(root: Path) -> tuple[dict[str, int], set[str]]:
    """Every regular file under ``root`` (relative path → size; the manifest excluded) and every directory."""
    files: dict[str, int] = {}
    dirs: set[str] = set()
    for dirpath, dirnames, filenames in os.walk(root):
        rel = os.path.relpath(dirpath, root)
        prefix = "" if rel == "." else rel.replace(os.sep, "/") + "/"
        dirs.update(prefix + d for d in dirnames)
        for f in filenames:
            if prefix or f != MANIFEST:
                files[prefix + f] = os.lstat(os.path.join(dirpath, f)).st_size
    return files, dirs


def _some(paths: list[str]) -> str:
    shown = ", ".join(paths[:_SHOW])
    return shown + (f" and {len(paths) - _SHOW} more" if len(paths) > _SHOW else "")


class _Partial:
    """A hidden partial directory and its lock file (held while this process writes)."""

    def __init__(self, parent: Path, prefix: str):
        name = f"{prefix}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.lock_path = parent / f"{name}.lock"
        self.path = parent / name
        # the lock first, the directory second (and removed in the reverse order): a
        # partial directory without a lock file is never one of ours
        self._fd = os.open(self.lock_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.write(self._fd, f"{os.getpid()}\n".encode())
        try:
            self.path.mkdir()
        except BaseException:
            self.release()
            raise

    def release(self) -> None:
        """Remove what is left of the partial directory, then the lock."""
        shutil.rmtree(self.path, ignore_errors=True)
        if self._fd is not None:
            with _ignoring_os_errors():
                os.unlink(self.lock_path)
            os.close(self._fd)
            self._fd = None


class _ignoring_os_errors:
    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        return exc_type is not None and issubclass(exc_type, OSError)


def _partials_in(directory: Path, prefix: str) -> list[tuple[Path, Path, int]]:
    """(partial directory, lock file, pid) of the partials named for ``prefix`` in ``directory``."""
    pattern = re.compile(re.escape(prefix) + _PARTIAL + r"\.lock")
    found = []
    try:
        names = os.listdir(directory)
    except OSError:
        return found
    for name in names:
        m = pattern.fullmatch(name)
        if m:
            found.append((directory / name[: -len(".lock")], directory / name, int(m["pid"])))
    return found


def _is_locked(lock_path: Path) -> bool:
    try:
        fd = os.open(lock_path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


class OutputDir:
    """Write one output of ``kind`` into ``target``: the checks at construction (before
    any work), the writing inside ``with``, the commit on a normal exit.

    Parameters
    ----------
    target : the output directory the user named
    kind : one of :data:`KINDS`
    overwrite : replace this kind's previous files even if the directory holds
        others or they were changed since (the others are kept)
    planned : top-level names the output will write (``"masks/"`` for a
        directory), checked for collisions before any work
    replaces : the kinds whose previous files this write replaces (default
        ``(kind,)``; tracks also drop the metrics computed from them)
    beside_others : the output is a few files added into a directory that
        holds others (metrics beside tracks): those do not block it

    ``with OutputDir(...) as tmp`` yields the partial directory to write into.  An
    exception (an interrupt included) removes it and leaves ``target`` as it was.
    """

    def __init__(self, target: str | os.PathLike[str], kind: str, *, overwrite: bool = False,
                 planned: Iterable[str] = (), replaces: Iterable[str] | None = None, beside_others: bool = False):
        if kind not in KINDS:
            raise ValueError(f"kind: expected one of {', '.join(KINDS)}, found {kind!r}")
        if os.fspath(target) == "":
            raise OutputError("the output path is empty; expected a directory to write into")
        self.target = Path(target)
        self.kind, self.overwrite = kind, bool(overwrite)
        self.tool = KINDS[kind]
        self.replaces = tuple(replaces) if replaces is not None else (kind,)
        self.beside_others = bool(beside_others)
        self._real = self._resolve()
        self._partial: _Partial | None = None
        self._remove_stale()
        self._check(tuple(planned))

    # ------------------------------------------------------------ pre-flight checks
    def _resolve(self) -> Path:
        t = self.target
        if os.path.islink(t) and not os.path.exists(t):
            raise OutputError(f"{t}: a symbolic link to {os.readlink(t)}, which does not exist; refusing to write "
                              "through it (create that directory, or choose another output)")
        real = Path(os.path.realpath(t))
        if real.exists() and not real.is_dir():
            raise OutputError(f"{t}: exists and is not a directory; refusing to replace it, nothing was changed")
        if not real.exists():
            try:
                real.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"{real.parent}: cannot create the output's parent directory "
                                  f"({exc.strerror})") from None
        return real

    def _where(self, rel: str = "") -> str:
        return str(self.target / rel) if rel else str(self.target)

    def _remove_stale(self) -> None:
        """Remove partials of dead writers (their lock is free); refuse if one is alive."""
        places = [(self._real.parent, f".{self._real.name}")]
        if self._real.is_dir():
            places.append((self._real, ""))
        for directory, prefix in places:
            for path, lock, pid in _partials_in(directory, prefix):
                if _is_locked(lock):
                    raise OutputError(f"{self.target}: another process (pid {pid}) is writing this output right "
                                      f"now ({path.name}); wait for it or choose another output")
                with interrupts.shielded():
                    shutil.rmtree(path, ignore_errors=True)
                    with _ignoring_os_errors():
                        os.unlink(lock)

    def _own_partial_name(self, name: str) -> bool:
        return re.fullmatch(_PARTIAL + r"(\.lock)?", name) is not None

    def _check(self, planned: tuple[str, ...]) -> None:
        real = self._real
        if not real.is_dir():
            self._existing = None
            return
        manifest = read_manifest(real)
        self._existing = manifest
        entries = sorted(n for n in os.listdir(real) if not self._own_partial_name(n))
        if manifest is None:
            if entries and not (self.overwrite or self.beside_others):
                raise OutputError(
                    f"{self.target}: exists and holds files {self.tool} did not write ({_some(entries)}); refusing "
                    f"to write there, nothing was changed.  Choose a new or empty directory, or pass --overwrite to "
                    f"add {self.tool}'s files beside them (nothing there is removed)")
        elif not self.overwrite:
            foreign = [] if self.beside_others else self._foreign(manifest)
            if foreign:
                raise OutputError(
                    f"{self.target}: holds files {self.tool} did not write ({_some(foreign)}); refusing to replace "
                    f"the output there, nothing was changed.  Pass --overwrite to replace only {self.tool}'s own "
                    "files and keep the others, or choose another directory")
            self._check_unchanged(manifest)
        for name in planned:
            self._check_collision(name.rstrip("/"), name.endswith("/"), manifest or {})

    def _owner(self, rel: str, manifest: Manifest) -> str | None:
        for kind, e in manifest.items():
            if rel in e.files or rel in e.dirs:
                return kind
        return None

    def _foreign(self, manifest: Manifest) -> list[str]:
        """Files under the target that no manifest entry lists and no nested output holds."""
        listed = {p for e in manifest.values() for p in e.files}
        foreign: list[str] = []

        def walk(directory: Path, prefix: str) -> None:
            for name in sorted(os.listdir(directory)):
                rel = prefix + name
                if not prefix and (name == MANIFEST or self._own_partial_name(name)):
                    continue
                path = directory / name
                st = os.lstat(path)
                if stat.S_ISDIR(st.st_mode):
                    if not os.path.lexists(path / MANIFEST):  # a nested output of ours is kept, not ours to judge
                        walk(path, rel + "/")
                elif rel not in listed:
                    foreign.append(rel)

        walk(self._real, "")
        return foreign

    def _check_unchanged(self, manifest: Manifest) -> None:
        for kind in self.replaces:
            e = manifest.get(kind)
            if e is None:
                continue
            for rel, size in e.files.items():
                path = self._real / rel
                try:
                    st = os.lstat(path)
                except FileNotFoundError:
                    continue
                if not stat.S_ISREG(st.st_mode) or (size is not None and st.st_size != size):
                    found = "not a regular file" if not stat.S_ISREG(st.st_mode) else f"{st.st_size} bytes"
                    raise OutputError(
                        f"{self._where(rel)}: changed since {KINDS[kind]} wrote it (manifest: {size} bytes, found "
                        f"{found}); refusing to replace it, nothing was changed.  Pass --overwrite to replace it anyway")

    def _check_collision(self, rel: str, is_dir: bool, manifest: Manifest) -> None:
        """Refuse when ``rel`` (or a directory above it) is there and is not ours to replace."""
        parts = rel.split("/")
        for i in range(1, len(parts) + 1):
            sub = "/".join(parts[:i])
            path = self._real / sub
            if not os.path.lexists(path):
                return
            last = i == len(parts)
            if os.path.isdir(path) and not os.path.islink(path) and (is_dir or not last):
                continue  # a directory where one is needed: files go into it
            owner = self._owner(sub, manifest)
            if owner in self.replaces:
                continue
            what = f"belongs to the {KINDS[owner]} output there" if owner else f"was not written by {self.tool}"
            raise OutputError(f"{self._where(sub)}: already there and {what}; refusing to write over it, nothing "
                              "was changed.  Choose another output directory")

    # ------------------------------------------------------------------ writing
    def __enter__(self) -> Path:
        try:
            if self._real.is_dir():
                self._partial = _Partial(self._real, "")
            else:
                self._partial = _Partial(self._real.parent, f".{self._real.name}")
        except OSError as exc:
            raise OutputError(f"{self.target}: cannot write the output there ({exc.strerror})") from None
        return self._partial.path

    def __exit__(self, exc_type, exc, tb) -> bool:
        partial, self._partial = self._partial, None
        if partial is None:
            return False
        if exc_type is not None:
            with interrupts.shielded():
                partial.release()
            return False
        try:
            interrupts.checkpoint()  # never commit after a signal, even one a library swallowed
            with interrupts.deferred():
                self._commit(partial.path)
        except BaseException:
            with interrupts.shielded():
                partial.release()
            raise
        with interrupts.shielded():
            partial.release()
        return False

    def _commit(self, tmp: Path) -> None:
        new_files, new_dirs = _tree(tmp)
        if not self._real.is_dir():  # a new output: one rename
            if os.path.lexists(self._real):
                raise OutputError(f"{self.target}: appeared while writing and is not a directory; nothing was "
                                  "written there")
            entry = ManifestEntry(self.kind, True, self._written_by(), new_files, tuple(sorted(new_dirs)))
            _write_manifest(tmp, {self.kind: entry}, tmp)
            try:
                os.rename(tmp, self._real)
            except OSError as exc:
                if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                    raise OutputError(f"{self.target}: appeared while writing (another process?); nothing was "
                                      "written there, run again") from None
                raise
            return
        self._commit_into(tmp, new_files, new_dirs)

    def _written_by(self) -> str:
        return f"{self.tool} (traffic-synth {__version__})"

    def _commit_into(self, tmp: Path, new_files: dict[str, int], new_dirs: set[str]) -> None:
        """Replace this kind's files inside the existing target, keeping everything else."""
        real = self._real
        current = read_manifest(real)
        if current is None and self._existing is not None:
            raise OutputError(f"{self.target}: its {MANIFEST} disappeared while writing; nothing was written there")
        manifest = current or {}
        if not self.overwrite:
            self._check_unchanged(manifest)
        for rel in sorted(new_files):
            self._check_collision(rel, False, manifest)
        for rel in sorted(new_dirs):
            self._check_collision(rel, True, manifest)
        old = [manifest[k] for k in self.replaces if k in manifest]
        old_files = {p for e in old for p in e.files}
        old_dirs = {d for e in old for d in e.dirs}
        made_dirs = {d for d in new_dirs if d in old_dirs or not os.path.lexists(real / d)}
        kept = {k: e for k, e in manifest.items() if k not in self.replaces}
        # 1. the journal: this kind incomplete, every path it may leave listed
        journal = ManifestEntry(self.kind, False, self._written_by(), {p: None for p in old_files | set(new_files)},
                                tuple(sorted(old_dirs | made_dirs)))
        _write_manifest(real, {**kept, self.kind: journal}, tmp)
        # 2. the new files in (each rename atomic), the old ones out
        for rel in sorted(new_dirs):
            (real / rel).mkdir(exist_ok=True)
        for rel in new_files:
            os.replace(tmp / rel, real / rel)
        for rel in old_files - set(new_files):
            path = real / rel
            if os.path.lexists(path) and not os.path.isdir(path):
                os.unlink(path)
        for rel in sorted(old_dirs - made_dirs, key=lambda d: d.count("/"), reverse=True):
            with _ignoring_os_errors():
                os.rmdir(real / rel)  # only when empty: a user's file in it keeps it
        # 3. complete
        entry = ManifestEntry(self.kind, True, self._written_by(), new_files, tuple(sorted(made_dirs)))
        _write_manifest(real, {**kept, self.kind: entry}, tmp)
