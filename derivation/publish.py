"""All-or-nothing outputs: a run builds its whole set of files in a staging folder beside
the output, then publishes it, under a lock, so that a kill at any instant leaves the old set or the new one.

    with publishing(parent, ["c", "c_f32"], tool="python -m codegen") as stage:
        (stage["c"] / "pam_ftc.h").write_text(...)        # fill every folder of the set
    # here parent/c and parent/c_f32 are the new set

Publication:
1. Every file of the staging folder is made 0644 (folders 0755) and fsynced; a marker
   ``.publish.json`` with each folder's content digest is written last and fsynced.
2. Each folder is swapped in with one atomic rename (Linux renameat2 RENAME_EXCHANGE when the old
   folder exists: old and new trade places), then the staging folder, which now holds the old set,
   is removed.
A kill before the marker leaves the old set and an unfinished staging folder; a kill after it, a
set that the next run on the same output completes (roll forward: every folder whose digest is not
the marker's is swapped in), saying so. So a set with several folders is never left mixed once the
next run starts, nothing is ever deleted before its replacement is in place, and no staging
folder survives the next run. An exception or Ctrl-C removes the staging folder and leaves the old set.

Concurrent runs on one output set are serialized: the second waits (and says so) on an flock of
the set's lock file under build/.locks (never in an output folder); other sets are not held up.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

MARKER = ".publish.json"
# Tests only: PAM_FTC_TEST_KILL_AT=<point> makes the process SIGKILL itself at that instant of a
# publication: "staged" (set written, no marker yet), "marked" (marker written, nothing swapped),
# "swapped-1" (the first entry swapped in, the others not), "published" (all swapped, stage not removed).
KILL_POINTS = ("staged", "marked", "swapped-1", "published")


def _test_kill(point: str) -> None:
    if os.environ.get("PAM_FTC_TEST_KILL_AT") == point:
        os.kill(os.getpid(), 9)
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _libc():
    try:
        lib = ctypes.CDLL(None, use_errno=True)
        lib.renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
        return lib
    except (OSError, AttributeError):
        return None


_LIBC = _libc()


def exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths (renameat2 RENAME_EXCHANGE); False if the system cannot."""
    if _LIBC is None:
        return False
    if _LIBC.renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def seal(folder: Path) -> None:
    """Make every file 0644 and folder 0755 under ``folder``, and fsync them all (files first)."""
    for root, dirs, files in os.walk(folder):
        for name in files:
            p = os.path.join(root, name)
            os.chmod(p, 0o644)
            fd = os.open(p, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.chmod(root, 0o755)
    for root, _, _ in sorted(os.walk(folder), key=lambda t: -t[0].count(os.sep)):
        _fsync_dir(Path(root))


def digest(folder: Path, skip: Sequence[str] = ()) -> str:
    """SHA-256 over the relative paths and bytes of every file under ``folder`` (entries in ``skip``
    at its top level left out); of its bytes if ``folder`` is a file."""
    h = hashlib.sha256()
    if folder.is_file():
        _feed(h, folder)
        return h.hexdigest()
    if not folder.is_dir():
        return "missing"
    for root, dirs, files in os.walk(folder):
        rel_root = Path(root).relative_to(folder)
        if rel_root == Path("."):
            dirs[:] = sorted(d for d in dirs if d not in skip)
            files = [f for f in files if f not in skip]
        dirs.sort()
        for name in sorted(files):
            rel = (rel_root / name).as_posix()
            h.update(rel.encode() + b"\0")
            _feed(h, Path(root) / name)
            h.update(b"\0")
    return h.hexdigest()


def _feed(h, path: Path) -> None:
    """Hash a file in 1 MiB blocks (a campaign's CSV may be hundreds of MB)."""
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)


def _stage_prefix(names: Sequence[str]) -> str:
    return ".staging-" + "+".join(names) + "-"


def lock_path(parent: Path, names: Sequence[str]) -> Path:
    """The lock file of one output set: under the checkout's build/.locks, named by a hash of the
    set's resolved paths (so no lock file ever sits in an output folder such as generated/)."""
    from .cli import BUILD
    key = "\0".join([str(Path(parent).resolve()), *sorted(names)])
    return BUILD / ".locks" / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.lock"


@contextlib.contextmanager
def locked(parent: Path, tool: str, names: Sequence[str] = ()) -> Iterator[None]:
    """An exclusive flock of the output set ``parent/names`` for the duration; says so when it has to
    wait. Another set in the same folder (build/ holds several) is not held up."""
    parent.mkdir(parents=True, exist_ok=True)
    path = lock_path(parent, names)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            shown = ", ".join(str(Path(parent) / n) for n in names) or str(parent)
            print(f"{tool}: another run is writing {shown}; waiting for it to finish", file=sys.stderr)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)          # releases the lock


def repair(parent: Path, names: Sequence[str], tool: str, keep: Sequence[str] = ()) -> None:
    """Finish or discard what an interrupted run left beside ``parent/names`` (call under the lock)."""
    if not parent.is_dir():
        return
    for stage in sorted(parent.glob(_stage_prefix(names) + "*")):
        marker = stage / MARKER
        if marker.is_file():
            try:
                want = json.loads(marker.read_text())
            except ValueError:
                want = None
            if isinstance(want, dict):
                done = [n for n in names if n in want and digest(parent / n, keep) != want[n]
                        and (stage / n).exists() and digest(stage / n, keep) == want[n]]
                for n in done:
                    _swap_in(stage / n, parent / n, keep)
                what = "completed the publication of an interrupted run" if done else \
                    "removed what an interrupted run left after publishing"
                print(f"{tool}: {what} in {parent} ({', '.join(names)})", file=sys.stderr)
        else:
            print(f"{tool}: removed the unfinished output of an interrupted run: {stage}", file=sys.stderr)
        shutil.rmtree(stage, ignore_errors=True)


def _swap_in(new: Path, target: Path, keep: Sequence[str]) -> None:
    """Put ``new`` at ``target`` in one rename; the old folder (if any) ends up at ``new``. A file
    simply replaces the old one (one rename)."""
    if new.is_file():
        if target.is_dir():
            raise IsADirectoryError(f"{target} is a folder, the new output a file")
        os.replace(new, target)
    elif target.is_dir():
        for name in keep:               # caches of the old folder move into the new one first
            if (target / name).exists() and not (new / name).exists():
                os.replace(target / name, new / name)
        if not exchange(new, target):
            side = new.with_name(new.name + ".old")
            os.replace(target, side)
            os.replace(new, target)
            os.replace(side, new)
    else:
        if target.exists() or target.is_symlink():
            raise FileExistsError(f"{target} exists and is not a folder")
        os.replace(new, target)


@contextlib.contextmanager
def publishing(parent: Path, names: Sequence[str], tool: str, keep: Sequence[str] = (),
               files: Sequence[str] = ()) -> Iterator[dict[str, Path]]:
    """Stage the folders ``parent/names`` and the files ``parent/files`` and publish them all-or-nothing
    (module docstring). Yields name -> staging path (the folders created empty; write the files).

    keep: entries of the old folders that are not part of the set (compile caches) and move over."""
    parent = Path(parent)
    entries = [*names, *files]
    with locked(parent, tool, entries):
        repair(parent, entries, tool, keep)
        stage = Path(tempfile.mkdtemp(prefix=_stage_prefix(entries) + f"{os.getpid()}-", dir=parent))
        try:
            folders = {n: stage / n for n in entries}
            for n in names:
                folders[n].mkdir()
            yield folders
            missing = [n for n in files if not folders[n].is_file()]
            if missing:
                raise RuntimeError(f"publishing: staged files not written: {missing}")
            seal(stage)
            _test_kill("staged")
            marker = stage / MARKER
            tmp = stage / (MARKER + ".tmp")
            tmp.write_text(json.dumps({n: digest(folders[n], keep) for n in entries}))
            os.chmod(tmp, 0o644)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, marker)
            _fsync_dir(stage)
            _test_kill("marked")
            for i, n in enumerate(entries):
                _swap_in(folders[n], parent / n, keep)
                if i == 0:
                    _test_kill("swapped-1")
            _fsync_dir(parent)
            _test_kill("published")
        finally:
            shutil.rmtree(stage, ignore_errors=True)


def publish_files(out: Path, files: dict[str, str | bytes], tool: str, keep: Sequence[str] = ()) -> None:
    """Publish ``files`` (relative path -> text or bytes) as the whole content of folder ``out``."""
    out = Path(out)
    with publishing(out.parent, [out.name], tool, keep) as stage:
        for rel, data in files.items():
            put(stage[out.name] / rel, data)


def put(path: Path, data: str | bytes) -> None:
    """Write one staged file: bytes as they are, text as UTF-8 with \\n line ends (parents created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8", newline="\n")
