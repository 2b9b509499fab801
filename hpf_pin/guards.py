"""Checks made before anything runs: sizes, memory, output paths, and the C++ parsers' output.

A run's log holds 16 arrays (:data:`hpf_pin.simulation.LOG_KEYS`) of one row per control
period; :func:`log_bytes` is its size. :func:`check_run_size` refuses a run whose
periods exceed :data:`MAX_STEPS`, or whose logs (with a working copy for the metrics and
the files) would take more than :data:`MEMORY_SHARE` of the memory available now, with
the estimate in the message. :func:`writable_dir` and :func:`writable_file` make sure an
output can be written before the run computes it (and :func:`removed_on_failure` removes the
folders they made if the command then fails); :func:`readable_file` and :func:`read_file`
that an input is a regular file (not a folder, FIFO, device or symlink loop) that can be
read. :func:`captured_stderr` catches what C++ code (urdfdom, inside Pinocchio) prints to
the process's stderr, so that only our own words reach the terminal.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
import tempfile
import threading
from pathlib import Path
from typing import Iterator, Optional, Sequence

from .errors import ConfigError

__all__ = ["MAX_STEPS", "MAX_SUBSTEPS", "MAX_RBF_NODES", "MAX_RBF_SIZE", "MEMORY_SHARE", "log_bytes",
           "available_memory", "check_run_size", "check_window", "writable_dir", "writable_file", "readable_file",
           "read_file", "read_text", "existing_dir", "MAX_URDF_BYTES", "removed_on_failure", "captured_stderr"]

MAX_STEPS = 100_000_000  # control periods of one run
MAX_SUBSTEPS = 1000  # integration steps per control period
MAX_RBF_NODES = 10_000  # nodes of one RBF network
MAX_RBF_SIZE = 200_000  # nodes x inputs of one RBF network (its work per period)
MAX_URDF_BYTES = 100 * 2**20  # a URDF file's size
MEMORY_SHARE = 0.5  # of the memory available when the run starts
_WORKING_COPY = 2.0  # the log, plus what the metrics and the files take while written


def log_bytes(steps: int, n: int, m: int, s: int) -> int:
    """Bytes of a run's log: ``steps`` rows of t, manipulability, 9 arrays of n, 3 of m and 2 of s float64."""
    return int(steps) * (2 + 9 * n + 3 * m + 2 * s) * 8


def available_memory() -> Optional[int]:
    """Bytes of memory available now (MemAvailable, else the free pages), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def _size(b: float) -> str:
    for unit, k in (("TB", 2**40), ("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if b >= k:
            return f"{b / k:.3g} {unit}"
    return f"{b:.0f} B"


def check_run_size(runs: Sequence[tuple[int, int, int, int]], field: str = "simulation.duration",
                   available: Optional[int] = None) -> int:
    """Refuse runs ``(steps, n, m, s)`` held in memory together that will not fit; returns their log bytes."""
    total = 0
    for steps, n, m, s in runs:
        if steps > MAX_STEPS:
            raise ConfigError(f"{field}: {steps:.3g} control periods: at most {MAX_STEPS:.0e} per run "
                              "(a larger simulation.dt, or a shorter duration)")
        total += log_bytes(steps, n, m, s)
    avail = available_memory() if available is None else available
    need = _WORKING_COPY * total
    if avail is not None and need > MEMORY_SHARE * avail:
        per = ", ".join(f"{steps:.3g} periods x {log_bytes(1, n, m, s)} B" for steps, n, m, s in runs[:3])
        raise ConfigError(f"{field}: the log would need about {_size(need)} ({per}{', ...' if len(runs) > 3 else ''}"
                          f", with its working copy): more than {MEMORY_SHARE:.0%} of the {_size(avail)} of memory "
                          "available; shorten the run or lengthen simulation.dt")
    return total


def check_window(sim, duration_given: bool = False) -> Optional[str]:
    """The metrics window of a ``simulation`` section must open before its run ends.

    ConfigError if the config itself puts ``settle_time`` past the last period; a warning
    (returned) when the run was shortened from the command line (``--duration``).
    """
    d, dt, s = float(sim.duration), float(sim.dt), float(sim.settle_time)
    last = (int(round(d / dt)) - 1) * dt  # [s] the last period's time
    if s <= last + 1e-12:
        return None
    if not duration_given:
        raise ConfigError(f"simulation.settle_time: {s:g}: the metrics window must open before the run ends "
                          f"(the last period is at t = {last:g} s of simulation.duration = {d:g} s)")
    return (f"the run ends at --duration {d:g} s, before the metrics window opens at simulation.settle_time = "
            f"{s:g} s: the windowed metrics will be null (the _full ones cover the run)")


# ------------------------------------------------------------------ output paths
def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def writable_dir(path: str | Path, field: str) -> Path:
    """``path`` as a folder that exists (created if needed) and can be written to (ConfigError otherwise).

    The folders it creates are noted for :func:`removed_on_failure`.
    """
    path = Path(path)
    try:
        blocked = path.exists() and not path.is_dir()
    except (OSError, ValueError):
        blocked = False  # mkdir says why below
    if blocked:
        raise ConfigError(f"{field}: {str(path)!r}: exists and is not a folder; give a folder to write into")
    missing = _missing(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe_write(path)
    except OSError as exc:
        raise ConfigError(f"{field}: {str(path)!r}: cannot write there ({_reason(exc)}); give a folder you can "
                          "write to") from None
    except ValueError as exc:  # a NUL byte in the path
        raise ConfigError(f"{field}: {str(path)!r}: not a usable path ({exc})") from None
    finally:
        made = [p for p in missing if os.path.isdir(p)]  # also those made before a deeper one failed
        for block in _MADE:
            block.extend(made)
    return path


# ------------------------------------------------------------------ folders a command made
_MADE: list[list[Path]] = []  # per open removed_on_failure() block: the folders writable_dir made meanwhile


def _missing(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet (so mkdir would create them), outermost first."""
    out: list[Path] = []
    try:
        while not os.path.lexists(path):
            out.append(path)
            if path.parent == path:
                break
            path = path.parent
    except ValueError:  # a NUL byte: nothing will be created
        return []
    return out[::-1]


@contextlib.contextmanager
def removed_on_failure() -> Iterator[list[Path]]:
    """If the block raises, the folders :func:`writable_dir` created in it are removed again, deepest first, each
    with the empty folders inside it, when no file is left in them: a refused or failed command leaves no folder
    it made. A folder that existed before the block is never removed; a file is never removed. Yields the list
    of the folders made so far."""
    made: list[Path] = []
    _MADE.append(made)
    try:
        yield made
    except BaseException:
        _remove_empty(made)
        raise
    finally:
        for i, block in enumerate(_MADE):
            if block is made:
                del _MADE[i]
                break


def _remove_empty(folders: Sequence[Path]) -> None:
    """Each folder and the folders inside it that are empty (bottom-up; a folder with a file in it stays)."""
    for top in sorted(set(folders), key=lambda p: -len(p.parts)):
        for folder, _, _ in sorted(os.walk(top), key=lambda w: -len(w[0])):
            with contextlib.suppress(OSError):
                os.rmdir(folder)  # only an empty folder goes


def probe_write(folder: Path) -> None:
    """OSError unless a file can be made in ``folder`` (a probe file, removed again)."""
    fd, probe = tempfile.mkstemp(prefix=".hpf-pin-probe-", dir=folder)
    os.close(fd)
    os.unlink(probe)


def writable_file(path: str | Path, field: str) -> Path:
    """``path`` as a file that can be (re)written: not a folder, in a folder that can be written to."""
    path = Path(path)
    try:
        is_dir = path.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if is_dir:
        raise ConfigError(f"{field}: {str(path)!r}: is a folder; give the path of a file")
    writable_dir(path.parent, field)
    return path


# ------------------------------------------------------------------ input files
def _kind(mode: int, what: str, folder: bool = False) -> Optional[str]:
    """What a file of ``mode`` is, when it is not a regular file (or, with ``folder``, not a folder); else None."""
    if stat.S_ISDIR(mode) if folder else stat.S_ISREG(mode):
        return None
    if stat.S_ISREG(mode):
        return f"is a file, not a {what}"
    if stat.S_ISDIR(mode):
        return f"is a folder, not a {what}"
    if stat.S_ISFIFO(mode):
        return f"is a FIFO (a named pipe), not a {what}"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return f"is a device, not a {what}"
    if stat.S_ISSOCK(mode):
        return f"is a socket, not a {what}"
    return f"is not a regular file, so not a {what}"


def _unreachable(path: Path, exc: OSError) -> str:
    """Why ``os.stat`` of ``path`` failed, in words."""
    if exc.errno == errno.ELOOP:
        return "is a symlink loop (its links lead back to themselves)"
    if exc.errno == errno.ENOENT:
        with contextlib.suppress(OSError, ValueError):
            if os.path.islink(path):
                return f"is a symlink to {os.readlink(path)!r}, which does not exist"
        return "does not exist"
    if exc.errno == errno.ENOTDIR:
        return "does not exist (a part of its path is a file, not a folder)"
    return f"is not a usable path ({_reason(exc)})"


def readable_file(path: str | Path, field: str, what: str = "file", max_bytes: Optional[int] = None,
                  error: type = ConfigError) -> Path:
    """``path`` as a regular file that can be read, of at most ``max_bytes``.

    Otherwise ``error`` (ConfigError) saying which: it does not exist, is a folder, a FIFO, a
    device, a socket, a symlink loop or a broken symlink, cannot be read, or is too large. The
    message is ``<field> '<path>' <why>`` (``field``: the words before the path, such as
    ``config file`` or ``robot.urdf: file``). Nothing is read; a FIFO is never opened.
    """
    path = Path(path)
    name = f"{field} {str(path)!r}"
    try:
        st = os.stat(path)
    except ValueError as exc:  # a NUL byte in the path
        raise error(f"{name} is not a usable path ({exc})") from None
    except OSError as exc:
        raise error(f"{name} {_unreachable(path, exc)}") from None
    kind = _kind(st.st_mode, what)
    if kind is not None:
        raise error(f"{name} {kind}")
    if max_bytes is not None and st.st_size > max_bytes:
        raise error(f"{name} is {_size(st.st_size)}: a {what} may be at most {_size(max_bytes)}")
    if not os.access(path, os.R_OK):
        raise error(f"{name} cannot be read (no read permission)")
    return path


def existing_dir(path: str | Path, field: str, what: str = "folder", error: type = ConfigError) -> Path:
    """``path`` as a folder that exists; otherwise ``error`` saying what it is (see :func:`readable_file`)."""
    path = Path(path)
    try:
        st = os.stat(path)
    except ValueError as exc:
        raise error(f"{field} {str(path)!r} is not a usable path ({exc})") from None
    except OSError as exc:
        raise error(f"{field} {str(path)!r} {_unreachable(path, exc)}") from None
    kind = _kind(st.st_mode, what, folder=True)
    if kind is not None:
        raise error(f"{field} {str(path)!r} {kind}")
    return path


def read_file(path: str | Path, field: str, what: str = "file", max_bytes: Optional[int] = None,
              error: type = ConfigError) -> bytes:
    """The bytes of ``path``, checked as :func:`readable_file` does, and again on the file it opened (without
    blocking: a FIFO put in its place meanwhile is refused, not waited on); at most ``max_bytes`` are read."""
    path = readable_file(path, field, what, max_bytes, error)
    name = f"{field} {str(path)!r}"
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise error(f"{name} cannot be read ({_reason(exc)})") from None
    with os.fdopen(fd, "rb") as f:
        kind = _kind(os.fstat(fd).st_mode, what)
        if kind is not None:
            raise error(f"{name} {kind}")
        try:
            data = f.read() if max_bytes is None else f.read(max_bytes + 1)
        except OSError as exc:
            raise error(f"{name} cannot be read ({_reason(exc)})") from None
    if max_bytes is not None and len(data) > max_bytes:
        raise error(f"{name} is more than {_size(max_bytes)}: a {what} may be at most {_size(max_bytes)}")
    return data


def read_text(path: str | Path, field: str, what: str = "file", max_bytes: Optional[int] = None,
              error: type = ConfigError) -> str:
    """The UTF-8 text of ``path`` as :func:`read_file` reads it, with universal newlines (as ``open()`` reads
    text); UnicodeDecodeError for bytes that are not UTF-8 (the caller says so in its words)."""
    text = read_file(path, field, what, max_bytes, error).decode("utf-8")
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


# ------------------------------------------------------------------ C++ output
_FD_LOCK = threading.RLock()


@contextlib.contextmanager
def captured_stderr(fds: Sequence[int] = (2,)) -> Iterator[list[str]]:
    """Send what is written to file descriptor 2 (and any other of ``fds``: 1 for stdout), by C and
    C++ code too, to a temporary file.

    The yielded list gets the lines written, once the block ends. A descriptor that cannot
    be duplicated is left alone. Other threads' output meanwhile is caught as well (the
    redirection is process-wide; it is meant to be brief).
    """
    lines: list[str] = []
    with _FD_LOCK, contextlib.ExitStack() as stack:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(AttributeError, ValueError, OSError):
                stream.flush()
        saved = []
        for fd in fds:
            try:
                keep = os.dup(fd)
            except OSError:
                continue
            tmp = stack.enter_context(tempfile.TemporaryFile())
            os.dup2(tmp.fileno(), fd)
            saved.append((fd, keep, tmp))
        try:
            yield lines
        finally:
            for fd, keep, tmp in reversed(saved):
                os.dup2(keep, fd)
                os.close(keep)
                tmp.seek(0)
                lines.extend(tmp.read().decode("utf-8", "replace").splitlines())


def parser_errors(lines: Sequence[str]) -> list[str]:
    """The error lines among what urdfdom printed (its ``Error:`` lines, without their source position)."""
    import re

    out = []
    for line in lines:
        text = line.strip()
        if text.startswith("Error:"):
            text = re.sub(r"(\d{20})\d{11,}", r"\1...", text[len("Error:"):].strip())  # a long number, shortened
            xml = re.match(r"Error=XML_ERROR_(\w+) ErrorID=\d+ \(0x[0-9a-fA-F]+\) Line number=(\d+)(?::\s*(.*))?", text)
            if xml:  # tinyxml's words
                kind, line_no, rest = xml.groups()
                text = f"not well-formed XML ({kind.lower().replace('_', ' ')}) at line {line_no}" + \
                       (f": {rest}" if rest else "")
            out.append(text)
    return out


@contextlib.contextmanager
def captured_logs(name: str) -> Iterator[list[str]]:
    """Keep the records of logger ``name`` (and its children) from the terminal; the list gets their messages."""
    import logging

    records: list[str] = []

    class _Keep(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    logger, handler = logging.getLogger(name), _Keep()
    propagate = logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield records
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


__all__ += ["parser_errors", "captured_logs"]
