"""Every path tvadapt writes, built from checked components and kept inside its output folder.

A component (a scenario's ``name``, a controller, a sub-study or case name, a fixed file name) is
one file-name segment: no path separators, not ``.`` or ``..``, no control characters, none of
the characters Windows refuses (``<>:"|?*``), no leading or trailing space, no trailing dot, at most
:data:`MAX_BYTES` bytes of UTF-8, never empty. Scenario files are shared between people, so a name
in one must never make tvadapt write elsewhere; it is refused with a one-line
:class:`~tvadapt.ScenarioError` naming its field.

:func:`inside` joins components under an output folder and checks, after resolving symbolic
links, that the result stays in the folder (a link ``OUT/runs -> /elsewhere`` is refused), and that
no entry already there differs from a new component only in case (the same entry on the
case-insensitive file systems of macOS and Windows, where one run would overwrite the other).
"""

from __future__ import annotations

import os
import unicodedata
from pathlib import Path

from ._errors import ScenarioError

MAX_BYTES = 200  # a file name is at most 255 bytes; room for "__<controller>" and a temporary's prefix and suffix
_WINDOWS = set('<>:"|?*')
_RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}


def component_problem(value) -> str | None:
    """Why ``value`` cannot be one file-name segment (None when it can)."""
    if not isinstance(value, str):
        return f"must be a string, got {type(value).__name__}"
    if value == "":
        return "must not be empty"
    if value in (".", ".."):
        return f"{value!r} is not a file name"
    for ch in value:
        if ch in "/\\":
            return f"must not contain a path separator ({ch!r})"
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            return f"must not contain control characters (U+{ord(ch):04X})"
        if ch in _WINDOWS:
            return f"must not contain {ch!r} (not allowed in file names on Windows)"
    if ".." in value:
        return "must not contain '..'"
    if value != value.strip():
        return "must not start or end with a space"
    if value.endswith("."):
        return "must not end with '.'"
    if value.split(".")[0].upper() in _RESERVED:
        return f"{value.split('.')[0]!r} is a reserved device name on Windows"
    if len(value.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        return f"at most {MAX_BYTES} bytes as UTF-8, got {len(value.encode('utf-8', 'surrogatepass'))}"
    return None


def component(value, field: str = "name") -> str:
    """``value`` if it is a safe file-name segment, else a ScenarioError ``FIELD: ..., got VALUE``."""
    problem = component_problem(value)
    if problem is not None:
        shown = repr(value)
        shown = shown if len(shown) <= 60 else shown[:57] + "..."
        raise ScenarioError(f"{field}: {problem}, got {shown} (it names files and folders tvadapt writes)")
    return value


def slug(text: str, fallback: str = "x") -> str:
    """A safe segment made from free text (a sweep key in a figure's name): runs of other characters -> '_'."""
    out, last = [], ""
    for ch in str(text):
        c = ch if (ch.isascii() and (ch.isalnum() or ch in "-_")) else "_"
        if not (c == "_" and last == "_"):
            out.append(c)
        last = c
    s = "".join(out).strip("_")[:MAX_BYTES]
    return s or fallback


def _resolve(p: Path) -> Path:
    return Path(os.path.realpath(p))


def inside(root, *parts: str, field: str = "name", new: bool = True) -> Path:
    """``root / parts[0] / parts[1] ...``, each part a checked component, kept inside ``root``.

    ``field``: the key named in an error about a part (``name`` for a scenario's name). Raises a
    ScenarioError when a part is not a safe segment, when the path leaves ``root`` once symbolic
    links are resolved, or (``new``) when an entry beside a part differs from it only in case.
    """
    root = Path(root)
    base = _resolve(root)
    path = root
    for part in parts:
        component(part, field)
        if new:
            _check_case(path, part, field)
        path = path / part
        real = _resolve(path)
        if real != base and not real.is_relative_to(base):
            raise ScenarioError(f"{field}: {path} leads outside the output folder {root} (to {real}); "
                                f"refusing to write there (remove the link)")
    return path


def _check_case(folder: Path, part: str, field: str) -> None:
    try:
        entries = os.listdir(folder)
    except OSError:  # not made yet: nothing to collide with
        return
    if part in entries:
        return
    low = part.casefold()
    for e in entries:
        if e.casefold() == low:
            raise ScenarioError(f"{field}: {part!r} differs only in case from {e!r} already in {folder} (the same entry "
                                f"on case-insensitive file systems); rename one of them")


NAME_MAX = 255  # bytes of one file-name segment on the usual file systems (ext4, APFS, NTFS in UTF-16 units)


def check_out(out, option: str = "--out") -> Path:
    """An output folder given by the user, checked before any work starts: a folder (or nothing yet, below a folder
    that can be written), not a file, no segment longer than :data:`NAME_MAX` bytes."""
    out = Path(out)
    _check_segments(out, option)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"{option} {out}: exists and is not a folder")
    _check_writable(out, option)
    return out


def check_out_file(path, option: str = "--out") -> Path:
    """An output file given by the user, checked before any work starts: new or a regular file (never a folder, a
    device, a pipe), in a folder that can be written, its name short enough for the temporary beside it."""
    from ._files import check_target
    path = Path(path)
    _check_segments(path, option)
    if len(os.fsencode(path.name)) > NAME_MAX - 20:  # write_atomic's ".NAME.XXXXXXXX.tmp"
        raise ScenarioError(f"{option} {path}: the file name is {len(os.fsencode(path.name))} bytes; at most {NAME_MAX - 20}")
    try:
        check_target(path)
    except ScenarioError as exc:
        raise ScenarioError(f"{option} {exc}") from None
    check_out(path.parent if str(path.parent) else Path("."), option)
    return path


def _check_segments(path: Path, option: str) -> None:
    for part in path.parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            raise ScenarioError(f"{option} {str(path)[:60]}...: a name of {size} bytes; the file system allows at most {NAME_MAX}")


def _check_writable(out: Path, option: str) -> None:
    """The nearest folder that exists at or above ``out`` must be a folder tvadapt may write (os.access: as root this
    is true of every folder but those of a read-only file system and of /proc)."""
    here = out.absolute()
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise ScenarioError(f"{option} {out}: {here} is not a folder")
    if not os.access(here, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option} {out}: cannot write in {here} (not writable)")
