"""Files written atomically: a crash leaves the old file or the new one, never a part of one.

A file is written with the mode any other new file of the user's gets (``0o666`` less the process's umask), not the
``0o600`` of the temporary file it is written as: others on the machine read results as the user's umask allows."""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

from ._errors import ScenarioError


def read_limited(path, what: str, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them; else a one-line ScenarioError.

    A device (``/dev/zero``), a pipe or a folder is refused without reading: an endless input never fills memory."""
    try:
        with open(path, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(f"{what}: {path}: not a regular file (a device, a pipe or a folder is not read)")
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ScenarioError(f"{what}: cannot read {path}: {exc.strerror}") from None
    if len(data) > limit:
        raise ScenarioError(f"{what}: {path}: larger than {limit} bytes (the most tvadapt reads)")
    return data


def check_target(path: Path) -> None:
    """``path`` may be written (replaced): nothing there yet, or a regular file. A folder, a device, a pipe or a
    socket is a one-line ScenarioError (as root, replacing ``/dev/full`` would replace the device node)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot write there: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError(f"{path}: is a folder, not a file (name the file to write)")
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(f"{path}: not a regular file (a device, a pipe or a socket); tvadapt writes only regular files")


def write_atomic(path: Path, write) -> Path:
    """Call ``write(tmp_path)``, fsync it, give it the user's mode (:func:`file_mode`), rename it over ``path``, fsync
    the folder.

    ``path`` must be new or a regular file (:func:`check_target`: never a folder or a device); a failure of the
    system (a full disk, a read-only folder, a name too long) is a one-line ScenarioError naming ``path``.

    A crash at any moment leaves either the old file or the new one under ``path`` (never a
    part of one); at worst a ``.NAME.*.tmp`` file is left beside it, which nothing reads.
    """
    path = Path(path)
    check_target(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise _write_error(path, exc) from None
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, file_mode())  # mkstemp made it 0o600; the mode before the rename: the file is never seen without it
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _write_error(path, exc) from None
        raise
    _fsync_dir(path.parent)
    return path


def umask() -> int:
    """The process's umask: read from ``/proc/self/status`` (Linux), else set and restored (``os.umask`` has no
    read-only form; the moment between the two calls is the only one at which it differs)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file as ``open`` creates it: ``0o666`` less the umask (0o644 under the usual 022)."""
    return 0o666 & ~umask()


def _write_error(path: Path, exc: OSError) -> ScenarioError:
    """A failed write as one line: the path and the system's reason (full disk, read-only, name too long, ...)."""
    why = exc.strerror or type(exc).__name__
    if exc.errno == errno.ENAMETOOLONG:
        why += " (a file name is at most 255 bytes)"
    return ScenarioError(f"{path}: cannot write: {why}")


def _fsync_dir(d: Path) -> None:
    """Make the rename itself durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def write_text_atomic(path, text: str) -> Path:
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    return write_atomic(Path(path), w)
