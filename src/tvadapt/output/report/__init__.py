"""``tvadapt report DIR``: a reproduce, sweep, tune or study folder as one self-contained HTML page.

Modules: :mod:`._markdown` (the Markdown subset tvadapt writes, everything escaped),
:mod:`._page` (headings, table of contents, figures as data URIs, the inline CSS) and
:mod:`._folders` (what each kind of folder contributes, recognised by its manifest). Users:
docs/report.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from ..._types import PathLike

import sys
from datetime import UTC, datetime
from pathlib import Path

from ..._errors import ScenarioError
from ._folders import EXPECTED, has_content, page_title, section
from ._page import Page, esc


def build(folder: PathLike) -> tuple[str, Page]:
    """The page's HTML and the ``Page`` it was built on (its figures, table of contents and warnings), without writing it."""
    from ..._version import __version__

    folder = Path(folder)
    if not folder.exists():
        raise ScenarioError(f"report {folder}: no such folder (expected {EXPECTED})")
    if not folder.is_dir():
        raise ScenarioError(f"report {folder}: not a folder (expected {EXPECTED})")
    if not has_content(folder):
        raise ScenarioError(f"report {folder}: nothing to report (expected {EXPECTED})")
    page = Page(folder)
    section(page, folder, 2, None)
    title = page_title(folder)
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    subtitle = f"The folder <code>{esc(folder)}</code>, reported by tvadapt {esc(__version__)} on {esc(when)}."
    footer = (f"One self-contained page: {len(page.figures)} figure(s) embedded as data URIs, no script, no external file; "
              f"made by <code>tvadapt report {esc(folder)}</code>.")
    return page.render(title, subtitle, footer), page


def report(folder: PathLike, out: PathLike | None = None, log: TextIO | None = None) -> Path:
    """Write the folder's report (default ``DIR/report.html``), atomically; return its path.

    The folder is recognised by its manifest (``claims.json``, ``sweep.json``, ``tune.json``,
    ``study.json``); any other folder contributes every ``summary.md`` and ``figures/*.png``
    found in it and its sub-folders. A missing, empty or damaged folder is a one-line
    :class:`~tvadapt.ScenarioError` naming the path and what was expected.
    """
    log = log or sys.stderr  # as it is when called, not as it was on import
    from ..._files import write_text_atomic
    from ..._paths import inside

    if out is not None and Path(out).is_dir():
        raise ScenarioError(f"--out {out}: is a folder; give the page's file name (e.g. {Path(out) / 'report.html'})")
    text, page = build(folder)
    # the default page stays in DIR (DIR/report.html a link to elsewhere is refused); --out is the user's own choice
    path = Path(out) if out is not None else inside(folder, "report.html", field="report")
    write_text_atomic(path, text)
    for w in page.warnings:
        log.write(f"tvadapt report: warning: {w}\n")
    log.write(f"tvadapt report: {path} ({len(text) / 1e6:.1f} MB, {len(page.figures)} figure(s)); open it in a browser\n")
    return path


__all__ = ["report", "build"]
