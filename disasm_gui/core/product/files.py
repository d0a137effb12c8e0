"""Reading input files and writing output files safely (products, states, JSON, CSV).

Reading (``read_bytes``): only a regular file is read, and only up to a stated size; a FIFO,
a device (``/dev/zero``), a folder or a file over the limit is refused before any byte is
read, with a message saying which.

Writing (``write_text``):

- ``-`` is standard output;
- a path that is (or links to) a regular file, or does not exist yet, is replaced
  atomically: the text goes to a temporary file in the same folder, is flushed to disk and
  renamed over the target. A symlink is followed (the link stays, its target gets the
  text); an existing file keeps its mode, a new one gets the umask's (0666 & ~umask) like
  any editor's. On any failure (a full disk, a read-only folder) the old file is untouched
  and the temporary file is removed;
- a device or a FIFO (``/dev/null``, ``/dev/stdout``, a named pipe) is written directly,
  never replaced;
- a temporary file has a fixed shape, ``.NAME.<pid>.disasm-tmp``: one left by a process
  killed mid-write (``kill -9``) is removed by the next write into that folder.

Failures raise ``OutputError`` (an ``OSError``) whose message names the path and the cause.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import sys

TMP_SUFFIX = ".disasm-tmp"
_TMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)" + re.escape(TMP_SUFFIX) + r"$")


class InputFileError(ValueError):
    """An input file that is not read: not a regular file, too large, unreadable."""


class OutputError(OSError):
    """An output that cannot be written; str() says which path and why."""

    def __init__(self, path, why):
        super().__init__(f"cannot write '{path}': {why}")
        self.path = str(path)
        self.why = why

    def __str__(self):
        return self.args[0]


def _kind(mode) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _size_text(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


def read_bytes(path, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; else InputFileError."""
    path = str(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputFileError(f"cannot read the {what}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"cannot read the {what}: it is {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise InputFileError(
            f"the {what} is {_size_text(st.st_size)}; files over {_size_text(limit)} are not read"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise InputFileError(f"cannot read the {what}: {exc.strerror or exc}") from None
    if len(data) > limit:  # grew while we looked
        raise InputFileError(f"the {what} is over {_size_text(limit)}; it is not read")
    return data


def umask() -> int:
    """The process umask, read without changing it where Linux says it."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def pid_alive(pid: int) -> bool:
    """Whether a process with this id runs (this one counts; one we may not signal counts too)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def clean_stale_temporaries(directory) -> list:
    """Remove the temporary files of writers that are gone (killed mid-write); returns them."""
    removed = []
    try:
        names = os.listdir(directory)
    except OSError:
        return removed
    for name in names:
        m = _TMP_RE.match(name)
        if m is None or pid_alive(int(m.group("pid"))):
            continue
        path = os.path.join(directory, name)
        try:
            os.unlink(path)
            removed.append(path)
        except OSError:
            pass
    return removed


def _why(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on the device (the old file, if any, is unchanged)"
    return exc.strerror or str(exc)


def resolve_target(path) -> str:
    """The file a write to ``path`` changes: symlinks followed."""
    return os.path.realpath(os.fspath(path))


def check_writable(path) -> None:
    """Raise OutputError now when ``path`` clearly cannot be written (no folder, a folder,
    no permission), so that a command fails before it does its work."""
    if str(path) == "-":
        return
    target, st = _target_stat(path)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(path, "it is a folder")
        if not os.access(target, os.W_OK):
            raise OutputError(path, "permission denied")
        return
    parent = os.path.dirname(target) or "."
    if not os.path.isdir(parent):
        raise OutputError(path, f"the folder '{os.path.dirname(os.fspath(path)) or '.'}' does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(path, f"the folder '{os.path.dirname(os.fspath(path)) or '.'}' is not writable")


def _target_stat(path):
    """(the file a write to ``path`` lands in, its os.stat or None when it does not exist);
    OutputError when it cannot be looked at."""
    target = resolve_target(path)
    try:
        return target, os.stat(target)
    except FileNotFoundError:
        return target, None
    except OSError as exc:
        raise OutputError(path, _why(exc)) from None


def write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` as the module docstring says."""
    if str(path) == "-":
        _write_stdout(data)
        return
    target, st = _target_stat(path)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(path, "it is a folder")
    if st is not None and not stat.S_ISREG(st.st_mode):
        _write_direct(path, target, data)
        return
    directory = os.path.dirname(target) or "."
    if st is not None and not os.access(directory, os.W_OK | os.X_OK) and os.access(target, os.W_OK):
        _write_direct(path, target, data)  # a writable file in a folder we cannot add to
        return
    mode = stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~umask()
    clean_stale_temporaries(directory)
    tmp = os.path.join(directory, f".{os.path.basename(target)}.{os.getpid()}{TMP_SUFFIX}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o600)
    except OSError as exc:
        raise OutputError(path, _why(exc)) from None
    try:
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fchmod(fd, mode)
            if st is not None and hasattr(os, "fchown"):
                try:
                    os.fchown(fd, st.st_uid, st.st_gid)
                except OSError:
                    pass  # not ours to give away: the file becomes the writer's
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise OutputError(path, _why(exc)) from None
        raise
    try:  # make the rename itself durable
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def _write_direct(path, target, data: bytes) -> None:
    try:
        with open(target, "wb") as fh:
            fh.write(data)
    except OSError as exc:
        raise OutputError(path, _why(exc)) from None


def _write_stdout(data: bytes) -> None:
    out = sys.stdout
    if out is None:
        raise OutputError("-", "standard output is closed")
    try:
        out.flush()
        buffer = getattr(out, "buffer", None)
        if buffer is not None:
            buffer.write(data)
        else:
            out.write(data.decode("utf-8"))
        out.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise OutputError("-", _why(exc)) from None


def write_text(path, text: str) -> None:
    """``write_bytes`` of UTF-8 text with '\\n' line ends."""
    write_bytes(path, text.encode("utf-8"))
