"""What hpf_pin writes: a folder replaced as a whole, a file replaced atomically, and only over its own.

**A folder** (a run, a comparison) is written by :func:`replaced_folder`: the new folder is staged
beside its destination ``P/NAME``, as ``P/.NAME.hpf-pin-new``; every file is written there and
flushed to disk, the manifest ``run.json`` last. Then the old folder is renamed aside
(``P/.NAME.hpf-pin-old``), the new one renamed in, ``P`` flushed, and the old one deleted. The
manifest holds ``format_version``, ``kind`` ("run" or "comparison"), ``write_id`` (a UUID of
this write), the versions that wrote it, and ``files``: every file below the folder (but
run.json) with its ``size`` [B] and ``sha256``. A writer holds an exclusive lock (``flock``)
on the staging folder and, while it swaps, on the old one; a reader (:func:`reading`) holds
a shared lock on the folder it reads: a reader sees one write or the other, never a mix. A
lock is on a folder, not on its path: it counts once the path is seen to name the folder
locked, after the lock was taken (a reader that waited through a swap then locks the folder
swapped in).

A command that dies in between leaves a leftover beside NAME. :func:`recover`, which every
write and read of NAME calls first, puts it right:

- NAME missing and ``.NAME.hpf-pin-old`` there: the old folder is renamed back;
- otherwise ``.NAME.hpf-pin-old`` is deleted, and so is ``.NAME.hpf-pin-new`` (never swapped in);
- a leftover whose writer is alive (it holds the lock) is left to it; one being put right is held
  (its exclusive lock) meanwhile, so two commands do not both put it right.

The leftovers have fixed names, so recovering costs two look-ups whatever else is in ``P``
(a sweep's thousands of kept run folders); two writers of one destination take turns.

**Only over its own.** :func:`check_folder` accepts a destination that does not exist, an
empty folder, or a folder whose run.json (of the same kind) lists every file in it; any
other file, or a folder without a run.json, is refused naming it, unless ``overwrite``: then
the folder is replaced as a whole, what was in it deleted once the new one is complete.
:func:`check_file` refuses an existing file unless ``overwrite``. Neither creates anything:
the folders above an output are made when it is written, and removed again if that fails.

**A file** is written by :func:`replacing` to a temporary file beside it, flushed, and renamed
over it. An OSError while writing a folder names the file being written, as its final path,
and says that the destination is unchanged (:class:`WriteError`).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import platform
import re
import shutil
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Callable, Iterator, Optional

from .errors import ClusterError, ConfigError
from .guards import probe_write

try:
    import fcntl
except ImportError:  # pragma: no cover (not POSIX: no locks, leftovers are always stale)
    fcntl = None

__all__ = ["MANIFEST", "FORMAT_VERSION", "KINDS", "Manifest", "Stage", "WriteError", "replaced_folder",
           "recover", "reading", "read_manifest", "verify", "check_folder", "check_file", "replacing",
           "write_text", "versions"]

MANIFEST = "run.json"  # the manifest of a folder hpf_pin wrote
FORMAT_VERSION = 2  # of the manifest this hpf_pin writes (and the newest it reads); 1 had no sizes or hashes
KINDS = ("run", "comparison")
NEW, OLD = "hpf-pin-new", "hpf-pin-old"  # the leftovers' suffixes: .NAME.hpf-pin-new, .NAME.hpf-pin-old
LOCK_WAIT = 600.0  # [s] a writer waits this long for another writer of the same destination
READ_WAIT = 60.0  # [s] a reader waits this long for a writer in the middle of its swap
_SHA256 = re.compile(r"[0-9a-f]{64}")


class WriteError(OSError):
    """An output could not be written; ``filename`` is the file (its final path), the destination is unchanged."""

    reason: str = ""  # the operating system's words
    kept: str = ""  # what the destination holds now

    @classmethod
    def of(cls, code: Optional[int], reason: str, filename: str, kept: str) -> "WriteError":
        exc = cls(code, f"cannot write ({reason}); {kept}", filename)
        exc.reason, exc.kept = reason, kept
        return exc


# ------------------------------------------------------------------ single files
@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) to write to; on success it is flushed and replaces ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent, strict=False)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    path = Path(path)
    with replacing(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
    return path


def _fsync_dir(path: Path, strict: bool = True) -> None:
    """Flush a folder's entries to disk (a filesystem that cannot is skipped; other errors raise if ``strict``)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        if strict:
            raise
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if strict and exc.errno not in (errno.EINVAL, errno.EOPNOTSUPP):  # not supported here
            raise
    finally:
        os.close(fd)


# ------------------------------------------------------------------ locks
# A lock is on a folder's inode, but readers and writers name the folder by its path, and a swap
# renames another folder to that path. So a lock counts only once the path is seen, after it was
# taken, to still name the folder locked; if a swap came between, it is taken again on what the
# path names now. While it is held, no swap can rename that folder away (a writer renames a
# folder only while it holds its exclusive lock).
UNLOCKED = -1  # what _lock returns where locks do not work: held, but without a lock


def _same(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the folder open as ``fd``."""
    try:
        st = os.stat(path)
    except OSError:
        return False
    held = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (held.st_dev, held.st_ino)


def _flock(fd: int, shared: bool, end: Optional[float]) -> Optional[bool]:
    """Lock ``fd``: True when held, False if the time ``end`` (monotonic [s]; None: no end) passed first, None if
    this filesystem has no locks."""
    mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
    try:
        if end is None:
            fcntl.flock(fd, mode)
            return True
        while True:
            try:
                fcntl.flock(fd, mode | fcntl.LOCK_NB)
                return True
            except BlockingIOError:
                if time.monotonic() >= end:
                    return False
                time.sleep(0.02)
    except OSError:  # no locks on this filesystem
        return None


def _lock(path: Path, shared: bool = False, wait: Optional[float] = 0.0, follow: bool = True) -> Optional[int]:
    """A descriptor of the folder ``path`` names, holding a flock taken while ``path`` named it (see above); None if
    ``path`` is missing or ``wait`` [s] passed (None: until the lock is free); :data:`UNLOCKED` where locks do not
    work. If a swap replaced the folder meanwhile, the one ``path`` names now is locked, unless not ``follow``."""
    if fcntl is None:
        return UNLOCKED
    end = None if wait is None else time.monotonic() + wait
    while True:
        try:
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        except OSError:
            return None
        got = _flock(fd, shared, end)
        if got and _same(fd, path):
            return fd
        os.close(fd)
        if got is None:
            return UNLOCKED
        if not got or not follow:
            return None


def _unlock(fd: Optional[int]) -> None:
    if fd is not None and fd != UNLOCKED:
        os.close(fd)  # closing releases the flock


# ------------------------------------------------------------------ leftovers
def _target(path: str | Path) -> Path:
    """The absolute destination: a symbolic link to a folder stands for that folder."""
    p = Path(os.path.abspath(path))
    return Path(os.path.realpath(p)) if p.is_symlink() else p


def _beside(dest: Path, suffix: str) -> Path:
    return dest.parent / f".{dest.name}.{suffix}"


def _exists(p: Path) -> bool:
    return os.path.lexists(p)


def _recover_one(dest: Path) -> list[str]:
    """Put right the leftovers beside ``dest``, each held (its exclusive lock) while it is removed or renamed back:
    one whose writer is alive, or that another command is putting right, is left alone."""
    new, old = _beside(dest, NEW), _beside(dest, OLD)
    done = []
    if _exists(new):
        fd = _lock(new, follow=False)
        if fd is not None:
            try:
                shutil.rmtree(new, ignore_errors=True)
            finally:
                _unlock(fd)
            done.append(f"removed {new.name}")
    if not _exists(old):
        return done
    missing = not _exists(dest)  # then a writer may be between its two renames: waited for
    fd = _lock(old, wait=READ_WAIT if missing else 0.0, follow=False)
    if fd is None:
        return done
    try:
        if not _exists(dest):
            try:
                os.rename(old, dest)
                done.append(f"restored {dest.name} from {old.name}")
            except OSError:
                if not _exists(dest):
                    raise  # else a writer swapped a new one in meanwhile; the old one goes next time
        else:
            shutil.rmtree(old, ignore_errors=True)
            done.append(f"removed {old.name}")
    finally:
        _unlock(fd)
    return done


def recover(path: str | Path) -> list[str]:
    """Put right what a write of folder ``path`` that died left beside it (see the module docstring), and of each
    folder above it that is missing; returns what was done, in words."""
    dest = _target(path)
    chain = [dest]
    while not _exists(chain[-1]) and chain[-1].parent != chain[-1]:
        chain.append(chain[-1].parent)
    done = []
    for p in reversed(chain):
        if p.name and p.parent.is_dir():
            done += _recover_one(p)
    return done


def _shared(path: Path) -> Optional[int]:
    """A shared lock on folder ``path`` (see :func:`_lock`); a writer between its two renames is waited for."""
    end = time.monotonic() + READ_WAIT
    while True:
        fd = _lock(path, shared=True, wait=LOCK_WAIT)
        if fd is not None or _exists(path) or not _exists(_beside(path, OLD)) or time.monotonic() >= end:
            return fd
        recover(path)  # waits while the writer holds the old folder (or puts back a dead writer's)


@contextlib.contextmanager
def reading(path: str | Path) -> Iterator[Path]:
    """Folder ``path`` recovered and held while the block reads it (a shared lock on it, and on the folders up to
    three above it that hpf_pin wrote, as a comparison holding the run): no writer swaps them meanwhile."""
    recover(path)
    dest = _target(path)
    held = [p for p in list(dest.parents)[:3] if (p / MANIFEST).is_file()][::-1] + [dest]
    fds = []
    try:
        for p in held:
            fds.append(_shared(p))
        yield Path(path)
    finally:
        for fd in reversed(fds):
            _unlock(fd)


# ------------------------------------------------------------------ the manifest
def versions() -> dict[str, str]:
    """The versions of hpf_pin, pinocchio, numpy and Python in this process."""
    import numpy as np
    import pinocchio

    from . import __version__

    return {"hpf_pin": __version__, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


@dataclass(frozen=True)
class Manifest:
    """A folder's run.json: its format version, kind, and files (name -> (size [B], SHA-256), None in version 1)."""

    path: Path
    format_version: int
    kind: str = "run"
    write_id: Optional[str] = None
    versions: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)

    @property
    def hashed(self) -> bool:
        return self.format_version >= 2


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _files(folder: Path) -> tuple[list[str], list[str]]:
    """(every file below ``folder``, every folder below it), as POSIX paths relative to it, sorted; a symbolic
    link counts as a file (it is not followed)."""
    files, dirs = [], []
    for root, dirnames, filenames in os.walk(folder):
        rel = Path(root).relative_to(folder)
        for d in list(dirnames):
            if os.path.islink(os.path.join(root, d)):
                dirnames.remove(d)
                filenames.append(d)
            else:
                dirs.append((rel / d).as_posix())
        files += [(rel / f).as_posix() for f in filenames]
    return sorted(files), sorted(dirs)


def _manifest(folder: Path, kind: str, write_id: str, extra: Optional[dict]) -> dict:
    """The run.json of the staged ``folder``: every file in it, and every folder in it that has its own run.json."""
    files, nested = [], {}
    for name in _files(folder)[0]:
        if name == MANIFEST:
            continue
        p = folder / name
        files.append({"name": name, "size": p.stat().st_size, "sha256": _sha256(p)})
        if p.name == MANIFEST:
            with contextlib.suppress(ConfigError):
                inner = read_manifest(p.parent)
                nested[Path(name).parent.as_posix()] = {"kind": inner.kind, "write_id": inner.write_id}
    info = {"format_version": FORMAT_VERSION, "kind": kind, "write_id": write_id, "versions": versions(),
            "files": files}
    if nested:
        info["folders"] = nested
    info.update(extra or {})
    return info


def _read_json(path: Path):
    from .guards import read_file

    try:
        return json.loads(read_file(path, "file", "JSON file").decode("utf-8"))  # not a FIFO, folder, device
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from None


def _entries(path: Path, listed, version: int) -> dict:
    """run.json's ``files``: names (version 1) or {name, size, sha256} (version 2), as name -> (size, sha) or None."""
    if not isinstance(listed, list):
        raise ConfigError(f"{path}: files must be a list, got {type(listed).__name__}; the run.json is corrupt")
    out = {}
    for i, e in enumerate(listed):
        name = e.get("name") if isinstance(e, dict) else e
        good = isinstance(name, str) and name and not Path(name).is_absolute() and ".." not in Path(name).parts
        if version >= 2:
            size, sha = (e.get("size"), e.get("sha256")) if isinstance(e, dict) else (None, None)
            good = good and isinstance(size, int) and not isinstance(size, bool) and size >= 0 \
                and isinstance(sha, str) and _SHA256.fullmatch(sha) is not None
            entry = (size, sha)
        else:
            entry = None
        if not good:
            what = "{name, size, sha256}" if version >= 2 else "a file name"
            raise ConfigError(f"{path}: files.{i}: {json.dumps(e)[:80]} is not {what} of a file in the folder; "
                              "the run.json is corrupt")
        out[name] = entry
    return out


def read_manifest(folder: str | Path) -> Optional[Manifest]:
    """The run.json of ``folder`` (None if it has none); ConfigError if it does not read or is too new."""
    path = Path(folder) / MANIFEST
    if not os.path.lexists(path):
        return None
    info = _read_json(path)
    version = info.get("format_version") if isinstance(info, dict) else None
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ConfigError(f"{path}: format_version must be a positive integer, got {version!r}")
    if version > FORMAT_VERSION:
        raise ConfigError(f"{path}: format_version {version} is newer than this hpf_pin reads "
                          f"(up to {FORMAT_VERSION}); update hpf_pin to read it")
    kind = info.get("kind", "run")
    if kind not in KINDS:
        raise ConfigError(f"{path}: kind {kind!r} is not one of {', '.join(KINDS)}")
    found = info.get("versions")
    files = _entries(path, info.get("files", []), version)
    return Manifest(path, version, kind, info.get("write_id"), dict(found) if isinstance(found, dict) else {}, files)


def verify(folder: str | Path, manifest: Manifest) -> None:
    """ConfigError naming the first file of ``manifest`` that is missing, or whose size or SHA-256 differs."""
    folder = Path(folder)
    for name, entry in manifest.files.items():
        p = folder / name
        if not p.is_file():
            raise ConfigError(f"{p}: missing, but {MANIFEST} lists it; the folder was changed after hpf_pin wrote it")
        if entry is None:
            continue
        size, sha = entry
        if p.stat().st_size != size:
            raise ConfigError(f"{p}: {p.stat().st_size} B, but {MANIFEST} lists {size} B; the file was changed or "
                              "truncated after hpf_pin wrote it")
        if _sha256(p) != sha:
            raise ConfigError(f"{p}: its SHA-256 differs from the one {MANIFEST} lists; the file was changed after "
                              "hpf_pin wrote it")


# ------------------------------------------------------------------ what may be replaced
def _names(names: list[str], most: int = 6) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def _foreign(dest: Path, kind: str) -> Optional[str]:
    """Why the existing folder ``dest`` is not hpf_pin's ``kind`` (None if it is, or is empty)."""
    files, dirs = _files(dest)
    if not files and not dirs:
        return None
    try:
        manifest = read_manifest(dest)
    except ConfigError as exc:
        return f"is not a folder hpf_pin can replace: {exc}"
    if manifest is None:
        top = sorted(os.listdir(dest))
        return f"is not a folder hpf_pin wrote (it has no {MANIFEST}) and holds {_names(top)}"
    if manifest.kind != kind:
        return f"is a {manifest.kind} hpf_pin wrote, not a {kind}"
    listed = set(manifest.files) | {MANIFEST}
    held = {p.as_posix() for n in listed for p in Path(n).parents}  # the folders the listed files are in
    other = [f for f in files if f not in listed] + [d for d in dirs if d not in held]
    if other:
        return f"holds {'a file' if len(other) == 1 else 'files'} hpf_pin did not write: {_names(sorted(other))}"
    return None


def _owned(path: Path, dest: Path, field: str, kind: str, overwrite: bool) -> bool:
    """Whether ``dest`` (``path`` as given) exists; ConfigError if it may not be replaced by a ``kind``."""
    if not dest.name:
        raise ConfigError(f"{field}: {str(path)!r}: a folder that cannot be replaced; give a folder below it")
    if not _exists(dest):
        return False
    if not dest.is_dir():
        raise ConfigError(f"{field}: {str(path)!r}: exists and is not a folder; give a folder to write into")
    why = None if overwrite else _foreign(dest, kind)
    if why:
        raise ConfigError(f"{field}: {str(path)!r} {why}; give a new or empty folder, or pass --overwrite to replace "
                          "it as a whole")
    return True


def _writable(path: Path, field: str, shown: str) -> None:
    """The nearest folder at or above ``path`` that exists can be written to (a probe file, removed again)."""
    top = path
    while not _exists(top) and top.parent != top:
        top = top.parent
    if not top.is_dir():
        raise ConfigError(f"{field}: {shown!r}: cannot write there ({str(top)!r} is not a folder)")
    try:
        probe_write(top)
    except OSError as exc:
        raise ConfigError(f"{field}: {shown!r}: cannot write there ({exc.strerror or exc}); give a folder you can "
                          "write to") from None


def _usable(path: Path) -> None:
    if "\0" in str(path):
        raise ValueError("embedded null byte")


def check_folder(path: str | Path, field: str = "--out", kind: str = "run", overwrite: bool = False) -> Path:
    """``path`` as a folder that a ``kind`` may replace (see the module docstring); ConfigError naming what is in
    the way otherwise. Leftovers of an earlier write are recovered first; nothing is created."""
    path = Path(path)
    try:
        _usable(path)
        dest = _target(path)
        recover(dest)
        exists = _owned(path, dest, field, kind, overwrite)
        _writable(dest.parent, field, str(path))
        if exists:
            _writable(dest, field, str(path))
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError(f"{field}: {str(path)!r}: cannot write there ({exc.strerror or exc}); give a folder you "
                          "can write to") from None
    except ValueError as exc:  # a NUL byte in the path
        raise ConfigError(f"{field}: {str(path)!r}: not a usable path ({exc})") from None
    return path


def check_file(path: str | Path, field: str, overwrite: bool = False) -> Path:
    """``path`` as a file that can be written: not a folder, an existing file only with ``overwrite``, in a folder
    that can be written to (made when the file is written). Nothing is created."""
    path = Path(path)
    try:
        _usable(path)
        if path.is_dir():
            raise ConfigError(f"{field}: {str(path)!r}: is a folder; give the path of a file")
        if _exists(path) and not overwrite:
            raise ConfigError(f"{field}: {str(path)!r} exists; pass --overwrite to replace it")
        _writable(Path(os.path.abspath(path)).parent, field, str(path))
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError(f"{field}: {str(path)!r}: cannot write there ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ConfigError(f"{field}: {str(path)!r}: not a usable path ({exc})") from None
    return path


# ------------------------------------------------------------------ writing a folder
@dataclass
class Stage:
    """The staging folder of a write in progress: ``path`` is where the files go, ``dest`` where they will be."""

    path: Path
    dest: Path

    @contextlib.contextmanager
    def open(self, name: str) -> Iterator[BinaryIO]:
        """A new file ``name`` in the staging folder (binary), flushed to disk when the block ends. An OSError
        names the file."""
        path = self.path / name
        try:
            with open(path, "wb") as f:  # the module's open: what a fault test patches
                yield f
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            if exc.filename is None:
                raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
            raise


def _make_parents(folder: Path, made: list[Path]) -> None:
    """Make ``folder`` and the folders above it that are missing; ``made`` gets those made, innermost first."""
    missing = []
    p = folder
    while not _exists(p):
        missing.append(p)
        p = p.parent
    for q in reversed(missing):
        try:
            os.mkdir(q)
        except FileExistsError:  # made meanwhile by another writer (a sweep's workers): theirs
            continue
        made.insert(0, q)


def _remove_empty(made: list[Path]) -> None:
    for q in made:
        with contextlib.suppress(OSError):
            os.rmdir(q)  # only if still empty


def _staging(new: Path, dest: Path, field: str, wait: float) -> Optional[int]:
    """Make and lock the staging folder ``new`` of ``dest``; another writer's is waited for up to ``wait`` [s].

    The folder made is this writer's once it holds its lock and it is still at ``new``, empty: until then it looks
    like a dead writer's, and a :func:`recover` may delete it (and another writer make its own there)."""
    end = time.monotonic() + wait
    while True:
        try:
            os.mkdir(new)
        except FileExistsError:
            recover(dest)  # a dead writer's staging folder goes
            if _exists(new) and time.monotonic() >= end:
                raise ConfigError(f"{field}: {str(dest)!r}: another hpf-pin command is writing it now (it holds "
                                  f"{new.name}); try again when it has finished") from None
            time.sleep(0.05)
            continue
        fd = _lock(new, wait=1.0, follow=False)  # a recover() holds it only for a moment
        if fd is None:
            continue  # deleted meanwhile, or another writer's now: made again, or waited for
        if not os.listdir(new):
            return fd
        shutil.rmtree(new, ignore_errors=True)  # a dead writer's, made there after this one's was deleted
        _unlock(fd)


def _swap(new: Path, dest: Path) -> None:
    """Move ``dest`` aside, ``new`` in, and delete the old one; on a failure before ``new`` is in, ``dest`` is put
    back. Nothing after the second rename raises (a leftover is for :func:`recover`)."""
    old = _beside(dest, OLD)
    held = _lock(dest, wait=None) if _exists(dest) else None  # its readers finish first (each holds it for one read)
    moved = held is not None
    if moved:
        try:
            os.rename(dest, old)
        except BaseException:
            _unlock(held)
            raise
    try:
        os.rename(new, dest)
    except BaseException:
        if moved:
            with contextlib.suppress(OSError):
                os.rename(old, dest)
            _unlock(held)
        raise
    with contextlib.suppress(OSError):
        _fsync_dir(dest.parent)
    if moved:
        shutil.rmtree(old, ignore_errors=True)
        _unlock(held)


def _named(exc: OSError, stage: Stage, shown: str, existed: bool, kind: str) -> OSError:
    """``exc`` as a WriteError naming the file at its final place (an OSError elsewhere is left as it is)."""
    where, new = str(stage.path), str(stage.dest)
    name = str(exc.filename) if exc.filename is not None else ""
    if not (isinstance(exc, WriteError) or name.startswith(where)):
        return exc
    final = (shown + name[len(where):]) if name.startswith(where) else name.replace(where, new)
    reason = exc.reason if isinstance(exc, WriteError) else (exc.strerror or str(exc))
    kept = f"{shown} is unchanged: it still holds the earlier {kind}" if existed else f"nothing was written to {shown}"
    return WriteError.of(exc.errno, reason, final, kept)


@contextlib.contextmanager
def replaced_folder(path: str | Path, kind: str = "run", overwrite: bool = False, field: str = "--out",
                    wait: float = LOCK_WAIT, extra: Optional[dict] = None,
                    keep_partial: Optional[Callable[[Path], bool]] = None) -> Iterator[Stage]:
    """Write folder ``path`` as a whole: the block writes into the yielded :class:`Stage`; when it ends, run.json
    (of ``kind``, plus ``extra``) is written and the staged folder replaces ``path``.

    An existing ``path`` must be hpf_pin's (:func:`check_folder`) unless ``overwrite``. If the block raises, the
    staged folder is deleted and ``path`` is unchanged; but a KeyboardInterrupt or a lost cluster
    (:class:`~hpf_pin.errors.ClusterError`) for which ``keep_partial(staging folder)`` is true commits what was
    written, then propagates.
    """
    shown = str(path)
    dest = _target(path)
    recover(dest)
    existed = _owned(Path(path), dest, field, kind, overwrite)
    stage, write_id = Stage(_beside(dest, NEW), dest), str(uuid.uuid4())
    made: list[Path] = []
    fd, created, committed = None, False, False
    try:
        _make_parents(dest.parent, made)
        fd = _staging(stage.path, dest, field, wait)
        created = True
        try:
            yield stage
        except (KeyboardInterrupt, ClusterError):
            if keep_partial is None or not keep_partial(stage.path):
                raise
            _commit(stage, kind, write_id, extra)
            committed = True
            raise
        _commit(stage, kind, write_id, extra)
        committed = True
    except BaseException as exc:
        if not committed:
            if created:
                shutil.rmtree(stage.path, ignore_errors=True)
            _remove_empty(made)
            if isinstance(exc, OSError):
                named = _named(exc, stage, shown, existed, kind)
                if named is not exc:
                    raise named from None
        raise
    finally:
        _unlock(fd)


def _commit(stage: Stage, kind: str, write_id: str, extra: Optional[dict]) -> None:
    """run.json into the staged folder, flushed; then the swap."""
    info = _manifest(stage.path, kind, write_id, extra)
    with stage.open(MANIFEST) as f:
        f.write((json.dumps(info, indent=2) + "\n").encode("utf-8"))
    _fsync_dir(stage.path)
    _swap(stage.path, stage.dest)
