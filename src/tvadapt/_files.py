"""Files written atomically: a crash leaves the old file or the new one, never a part of one.

A file is written with the mode any other new file of the user's gets (``0o666`` less the process's umask), not the
``0o600`` of the temporary file it is written as: others on the machine read results as the user's umask allows."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path: Path, write) -> Path:
    """Call ``write(tmp_path)``, fsync it, give it the user's mode (:func:`file_mode`), rename it over ``path``, fsync
    the folder.

    A crash at any moment leaves either the old file or the new one under ``path`` (never a
    part of one); at worst a ``.NAME.*.tmp`` file is left beside it, which nothing reads.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, file_mode())  # mkstemp made it 0o600; the mode before the rename: the file is never seen without it
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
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
