"""A study's folder (the ``--out`` of ``sweep`` and ``tune``): whose it is, and its one writer.

Whose. A study writes ``study.json`` into its folder: ``{"kind": "sweep" | "tune", "format_version",
"hpf_pin", "name", "identity", "files"}``, the identity being what a ``--resume`` must repeat (a sweep's
fields; a tuning's searched fields and ranges, seed, J's position scale and the run_id of trial 0, the
config as given). A folder is used only if it is new or empty, or if it is hpf_pin's own study of that kind:
a ``study.json`` that says so or, for a study written before the manifest, a ``results.csv`` /
``trials.csv`` whose header is a sweep's / a tuning's. In its own folder a study rewrites its own files
(:data:`OWN_FILES`) and nothing else; any other file there (the user's notes) is left alone. A folder that
holds anything else is refused (exit 2 naming a file), whatever the flags: a user's ``summary.md`` in a
folder that is no study is never replaced. An earlier study needs ``--resume`` (continue it) or
``--overwrite`` (delete its own files, then start afresh).

One writer. ``.hpf-pin.lock`` in the folder holds the writer's PID and host, and an exclusive ``flock``
on it is held for the command's lifetime; the OS drops it when the process ends, however it ends (a
SIGKILL leaves the file, but no lock: the next command takes it). A second command on the folder exits 2
at once, naming the PID and host. ``flock`` is reliable on local filesystems; on a network filesystem two
hosts may not see each other's locks.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import socket
import stat
import time
from pathlib import Path
from typing import Callable, Optional

from ..errors import ConfigError

__all__ = ["MANIFEST", "LOCK", "FORMAT_VERSION", "OWN_FILES", "FolderLock", "StudyFolder", "sweep_folder",
           "tune_folder"]

MANIFEST = "study.json"
LOCK = ".hpf-pin.lock"
FORMAT_VERSION = 1  # of study.json
#: Each kind's table first, then the other files (and folders) it writes into its folder.
OWN_FILES = {"sweep": ("results.csv", "results.parquet", "summary.md", "figure.png", "dask.log", "runs"),
             "tune": ("trials.csv", "tuned.yaml", "report.md", "figure.png", "dask.log")}
_FOLDERS = ("runs",)  # a sweep's --keep-logs run folders
# what hpf_pin leaves while it writes: a file being replaced (runfolder.replacing), a writability probe
_SCRATCH = re.compile(r"^\.(.+)\.[0-9a-f]{12}\.tmp.*$|^\.hpf-pin-probe-.*$")


# ------------------------------------------------------------------ one writer
class FolderLock:
    """An exclusive ``flock`` on ``folder/.hpf-pin.lock``, which holds the writer's PID and host."""

    def __init__(self, folder: Path, command: str = ""):
        self.path = Path(folder) / LOCK
        self.command = command
        self.fd: Optional[int] = None

    def acquire(self) -> None:
        """Take the lock, or ConfigError naming the command that holds it."""
        while self.fd is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                why = "a symbolic link" if exc.errno == errno.ELOOP else exc.strerror or str(exc)
                raise ConfigError(f"--out: {self.path}: cannot open the study's lock file ({why})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _holder(fd) if exc.errno in (errno.EWOULDBLOCK, errno.EACCES) else None
                os.close(fd)
                if holder is None:
                    raise ConfigError(f"--out: {self.path}: cannot lock the study ({exc.strerror or exc}); "
                                      "a study folder must be on a local filesystem") from None
                raise ConfigError(f"--out: {self.path.parent} is in use: another hpf-pin command ({holder}) "
                                  "writes this study; wait for it to end, or choose another --out") from None
            try:  # the file a previous writer unlinked as we opened it is no lock: open the path again
                same = os.stat(self.path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same or not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                continue
            self.fd = fd
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, (json.dumps(info) + "\n").encode(), 0)

    def release(self) -> None:
        """Remove the lock file and drop the lock (removed first, while held, so no one locks a stale file)."""
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _holder(fd: int) -> str:
    """``PID 123 on host``, from the lock file the holder wrote (it may be writing it now)."""
    for _ in range(20):
        try:
            info = json.loads(os.pread(fd, 4096, 0).decode("utf-8", errors="replace") or "null")
        except ValueError:
            info = None
        if isinstance(info, dict) and "pid" in info:
            what = f"hpf-pin {info['command']}, " if info.get("command") else ""
            return f"{what}PID {info['pid']} on {info.get('host', 'an unknown host')}"
        time.sleep(0.05)
    return "PID unknown"


# ------------------------------------------------------------------ whose folder
def _entries(out: Path) -> list[str]:
    """The names in ``out`` but the lock file and hpf_pin's scratch files, sorted."""
    try:
        names = os.listdir(out)
    except FileNotFoundError:
        return []
    return sorted(n for n in names if n != LOCK and not _SCRATCH.match(n))


def _header(path: Path) -> Optional[list[str]]:
    """The first record of a CSV file (None if it is no regular file or has no whole first line)."""
    import csv
    import io

    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except OSError:
        return None
    if b"\n" not in head:
        return None
    line = head[:head.index(b"\n") + 1].decode("utf-8", errors="replace")
    return next(csv.reader(io.StringIO(line, newline="")), None)


def _recognised(out: Path) -> Optional[str]:
    """The kind of a study written before study.json (a results.csv / trials.csv with its header), or None."""
    from .table import is_results_header
    from .tune import is_trials_header

    for kind, test in (("sweep", is_results_header), ("tune", is_trials_header)):
        header = _header(out / OWN_FILES[kind][0])
        if header is not None and test(header):
            return kind
    return None


def _read_manifest(path: Path) -> dict:
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            raise ValueError("not a regular file")
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("kind") not in OWN_FILES:
            raise ValueError("no study kind")
        version = data.get("format_version")
        if not isinstance(version, int):
            raise ValueError("no format version")
    except (OSError, ValueError) as exc:
        raise ConfigError(f"--out: {path}: not a manifest of an hpf-pin study ({exc}); choose another --out") from None
    if version > FORMAT_VERSION:
        raise ConfigError(f"--out: {path}: written by a newer hpf-pin (study format {version}; this one reads up to "
                          f"{FORMAT_VERSION}); use that version, or choose another --out")
    return data


class StudyFolder:
    """A study's ``--out`` for the command's lifetime: locked, then checked (:meth:`__enter__`); then
    :meth:`begin` (when the engine has started) clears an overwritten study and writes study.json.

    ``check`` validates the folder's table for ``--resume`` (ConfigError naming the line); ``identity`` is
    what a resumed study must repeat.
    """

    def __init__(self, out: Path, kind: str, name: str, identity: dict, resume: bool = False,
                 overwrite: bool = False, check: Optional[Callable[[Path], None]] = None,
                 describe: Optional[Callable[[str, object, object], str]] = None):
        self.out, self.kind, self.name, self.identity = Path(out), kind, name, identity
        self.resume, self.overwrite, self.check, self.describe = resume, overwrite, check, describe
        self.lock = FolderLock(self.out, kind)
        self.earlier: Optional[str] = None  # how an earlier study there was recognised
        self.files: list[str] = []  # what the earlier study's manifest lists
        self.began = False

    def __enter__(self) -> "StudyFolder":
        if self.resume and self.overwrite:
            raise ConfigError("--resume, --overwrite: give one or the other (continue the study in --out, or "
                              "replace it)")
        self.lock.acquire()
        try:
            self._classify()
        except BaseException:
            self.lock.release()
            raise
        return self

    def __exit__(self, kind, *exc) -> None:
        try:
            if self.began:
                self._write_manifest()  # the files written by now
        except Exception:
            if kind is None:
                raise  # else the error on its way out is the one to tell
        finally:
            self.lock.release()

    # ----------------------------------------------------------- checks (before anything runs)
    def _classify(self) -> None:
        names = _entries(self.out)
        if not names:
            return  # new or empty
        if MANIFEST in names:
            manifest = _read_manifest(self.out / MANIFEST)
            kind, how, self.files = manifest["kind"], f"its {MANIFEST}", list(manifest.get("files") or [])
        else:
            kind, how, manifest = _recognised(self.out), None, None
            if kind is not None:
                how = f"its {OWN_FILES[kind][0]}"
        if kind is None:
            own = [n for n in names if n in OWN_FILES[self.kind]]
            raise ConfigError(f"--out: {self.out / (own or names)[0]}: not written by hpf-pin (the folder is neither "
                              f"empty nor an hpf-pin {self.kind}); give a new or empty folder as --out")
        if kind != self.kind:
            raise ConfigError(f"--out: {self.out} holds an hpf-pin {kind} ({how}), not a {self.kind}; choose another "
                              "--out")
        self.earlier = how
        if not (self.resume or self.overwrite):
            raise ConfigError(f"--out: {self.out} holds an earlier {self.kind} ({how}); pass --resume to continue it "
                              "or --overwrite to replace it, or choose another --out")
        self._check_own_types(names)
        if self.resume:
            if manifest is not None:
                self._check_identity(manifest.get("identity") or {})
            if self.check is not None:
                self.check(self.out)

    def _own(self, names: list[str]) -> list[str]:
        mine = set(OWN_FILES[self.kind]) | set(self.files) | {MANIFEST}
        return [n for n in names if n in mine]

    def _check_own_types(self, names: list[str]) -> None:
        """The study's own names are its files (and its runs/ folder), not something else put there."""
        for n in self._own(names):
            path = self.out / n
            mode = os.lstat(path).st_mode
            want_dir = n in _FOLDERS
            if (stat.S_ISDIR(mode) if want_dir else stat.S_ISREG(mode)):
                continue
            from .table import _kind

            what = _kind(mode) if not stat.S_ISREG(mode) else "a file"
            raise ConfigError(f"--out: {path}: {what}, where the {self.kind} writes "
                              f"{'a folder' if want_dir else 'a file'}; move it away or choose another --out")

    def _check_identity(self, old: dict) -> None:
        for key, value in self.identity.items():
            if key in old and old[key] != value:
                what = (self.describe(key, old[key], value) if self.describe else
                        f"has another {key} ({old[key]!r}; this one: {value!r})")
                raise ConfigError(f"--resume: {self.out}: the {self.kind} there {what}; choose another --out "
                                  "(or --overwrite to replace it)")

    # ----------------------------------------------------------- writing (once the engine is up)
    def begin(self) -> None:
        """An overwritten study's own files deleted (nothing else); study.json written."""
        if self.overwrite and self.earlier is not None:
            for n in self._own(_entries(self.out)):
                path = self.out / n
                if n in _FOLDERS:
                    _clear_runs(path)
                else:
                    path.unlink()
        self.began = True
        self._write_manifest()

    def _write_manifest(self) -> None:
        from .. import __version__
        from ..runfolder import write_text

        names = set(_entries(self.out))
        files = sorted({MANIFEST, *self.files, *(n for n in OWN_FILES[self.kind] if n in names)})
        data = {"kind": self.kind, "format_version": FORMAT_VERSION, "hpf_pin": __version__, "name": self.name,
                "identity": self.identity, "files": files}
        write_text(self.out / MANIFEST, json.dumps(data, indent=2) + "\n")


def _clear_runs(path: Path) -> None:
    """Delete the run folders' own files in a sweep's runs/ (:data:`hpf_pin.runfolder.RUN_FILES`), and the
    folders left empty; anything else stays."""
    from ..runfolder import RUN_FILES

    for run in sorted(path.iterdir()):
        if run.is_symlink() or not run.is_dir() or not (run / "run.json").is_file():
            continue
        for f in run.iterdir():
            if f.name in RUN_FILES and (f.is_file() or f.is_symlink()):
                f.unlink()
        _rmdir(run)
    _rmdir(path)


def _rmdir(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:
        pass  # not empty: what is left is not the study's


# ------------------------------------------------------------------ the two kinds
def sweep_folder(out: Path, study, resume: bool = False, overwrite: bool = False) -> StudyFolder:
    """The StudyFolder of a sweep: its identity is its fields; ``--resume`` validates its results.csv."""
    from .table import check_table

    def check(folder: Path) -> None:
        check_table(folder, study.fields, resume=True)

    def describe(key, old, new) -> str:
        return (f"swept other fields ({', '.join(old)}; this one: {', '.join(new)}): its table has other columns "
                "than this study's")

    return StudyFolder(out, "sweep", study.name, {"fields": list(study.fields)}, resume, overwrite, check, describe)


def tune_folder(out: Path, tuning, resume: bool = False, overwrite: bool = False) -> StudyFolder:
    """The StudyFolder of a tuning: its identity is its searched fields and ranges, its seed, J's position
    scale and trial 0's run_id; ``--resume`` validates its trials.csv against ``tuning.trials``."""
    from .tune import read_trials

    def check(folder: Path) -> None:
        read_trials(folder / "trials.csv", tuning)

    words = {"params": "searched other fields or ranges", "seed": "had another seed",
             "position_scale": "measured J with another position scale",
             "start": "started from another config (trial 0's run_id)"}

    def describe(key, old, new) -> str:
        return f"{words.get(key, f'had another {key}')} ({_short(old)}; this one: {_short(new)})"

    identity = {"params": [p.describe() for p in tuning.params], "seed": tuning.seed,
                "position_scale": tuning.position_scale, "start": tuning.task(0, None).run_id}
    return StudyFolder(out, "tune", tuning.name, identity, resume, overwrite, check, describe)


def _short(v) -> str:
    return ", ".join(map(str, v)) if isinstance(v, list) else str(v)
