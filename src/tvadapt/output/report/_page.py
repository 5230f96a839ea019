"""The HTML page: headings with ids and the table of contents, figures as data URIs, tables, the inline CSS.

Self-contained by construction: the only resources the page names are ``data:`` URIs of the
PNG files read here; there is no script, no external style sheet and no web font (the system's
sans-serif and monospace fonts), so it opens offline, from any folder, and prints.
"""

from __future__ import annotations

import base64
import html
import json
import re
import struct
from pathlib import Path

from ..._errors import ScenarioError
from . import _markdown as markdown

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

CSS = """
:root { --ink: #1d232b; --muted: #5b6672; --rule: #d5dbe1; --band: #f3f5f8; --accent: #1f5f99;
        --good: #1b7a3d; --good-bg: #e3f3e8; --bad: #a4262c; --bad-bg: #fbe6e7; --na: #5b6672; --na-bg: #eceff2; }
* { box-sizing: border-box; }
html { font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", "Liberation Sans", Arial, sans-serif;
       font-size: 15px; line-height: 1.5; color: var(--ink); background: #fff; }
body { margin: 0 auto; max-width: 1180px; padding: 1.5rem 2rem 4rem; }
h1 { font-size: 1.75rem; margin: 0 0 .25rem; }
h2 { font-size: 1.35rem; margin: 2.2rem 0 .6rem; padding-top: .6rem; border-top: 2px solid var(--rule); }
h3 { font-size: 1.12rem; margin: 1.6rem 0 .5rem; }
h4, h5, h6 { font-size: 1rem; margin: 1.2rem 0 .4rem; }
p, ul, ol { margin: .45rem 0 .8rem; }
a { color: var(--accent); }
code, pre { font-family: "DejaVu Sans Mono", "Liberation Mono", Menlo, Consolas, monospace; font-size: .86em; }
code { background: var(--band); padding: .05em .3em; border-radius: 3px; }
pre { background: var(--band); padding: .7rem .9rem; overflow-x: auto; border-radius: 4px; white-space: pre-wrap; }
pre code { background: none; padding: 0; }
blockquote { margin: .6rem 0; padding: .1rem 1rem; border-left: 4px solid var(--rule); color: var(--muted); }
.subtitle { color: var(--muted); margin: 0 0 1rem; }
.lead p { margin: .3rem 0 .5rem; }
.lead figure { margin: .6rem 0 1rem; }
.lead figure img { max-height: 62vh; width: auto; }
.table { overflow-x: auto; margin: .5rem 0 1rem; }
table { border-collapse: collapse; font-size: .88rem; }
th, td { border: 1px solid var(--rule); padding: .28rem .55rem; text-align: left; vertical-align: top; }
th { background: var(--band); font-weight: 600; }
tbody tr:nth-child(even) td { background: #fafbfc; }
td { overflow-wrap: break-word; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.kv th { width: 14rem; }
.verdict, .tally { print-color-adjust: exact; -webkit-print-color-adjust: exact;
           display: inline-block; padding: .05rem .45rem; border-radius: 3px; font-weight: 600; white-space: nowrap; }
.holds { color: var(--good); background: var(--good-bg); }
.does-not-hold { color: var(--bad); background: var(--bad-bg); }
.not-comparable { color: var(--na); background: var(--na-bg); }
.warn { color: var(--bad); }
nav.toc { background: var(--band); border: 1px solid var(--rule); border-radius: 4px; padding: .6rem 1.2rem; margin: 1rem 0 1.5rem; }
nav.toc > strong { display: block; margin-bottom: .2rem; }
nav.toc ul { margin: .1rem 0; padding-left: 1.2rem; }
nav.toc li { margin: .1rem 0; }
figure { margin: 1rem 0 1.6rem; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid var(--rule); }
figcaption { color: var(--muted); font-size: .9rem; margin-top: .3rem; }
details > summary { cursor: pointer; color: var(--accent); }
footer { margin-top: 3rem; color: var(--muted); font-size: .85rem; border-top: 1px solid var(--rule); padding-top: .6rem; }
@media print {
  html { font-size: 11pt; }
  body { max-width: none; padding: 0; }
  nav.toc { break-after: page; }
  h2, h3 { break-after: avoid; }
  figure, tr { break-inside: avoid; }
  .table { overflow: visible; }
  table { font-size: 8.5pt; width: 100%; }
  a { color: inherit; text-decoration: none; }
  details > *:not(summary) { display: block; }
  pre { white-space: pre-wrap; }
}
@page { margin: 15mm 12mm; }
"""


def esc(text) -> str:
    return html.escape(str(text), quote=True)


def png_size(data: bytes, path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk; a file that is not a whole PNG is a one-line error."""
    if len(data) < 33 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise ScenarioError(f"{path}: not a PNG image (expected a figure written by tvadapt)")
    w, h = struct.unpack(">II", data[16:24])
    if w == 0 or h == 0:
        raise ScenarioError(f"{path}: a PNG image of size {w}x{h}")
    return w, h


def fmt(v) -> str:
    """A table value: floats to 4 significant digits, lists and dicts as compact JSON, None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(", ", ": "))
    return str(v)


class Page:
    """The page being built: HTML fragments in order, the headings for the table of contents, the figures."""

    def __init__(self, root: Path):
        self.root = root
        self.parts: list[str] = []
        self.toc: list[tuple[int, str, str]] = []  # (level, text, id)
        self.ids: set[str] = set()
        self.figures: list[Path] = []  # every image embedded, in order
        self.embedded: set[Path] = set()  # the same, resolved: a figure a summary shows is not shown again
        self.warnings: list[str] = []
        self.lead: list[str] = []  # the first screen, above the table of contents: a figure and the verdicts in short
        self.folder_ids: dict[Path, str] = {root.resolve(): "top"}  # a folder rendered as a section -> its heading's id
        self.folder_links: list[tuple[Path, str]] = []  # links to folders, resolved when the page is assembled

    # --- headings --------------------------------------------------------------------
    def anchor(self, text: str) -> str:
        base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
        a, k = base, 2
        while a in self.ids:
            a, k = f"{base}-{k}", k + 1
        self.ids.add(a)
        return a

    def heading_html(self, level: int, inner: str, text: str) -> str:
        a = self.anchor(text)
        if level <= 4:
            self.toc.append((level, text, a))
        return f'<h{level} id="{a}">{inner}</h{level}>'

    def heading(self, level: int, text: str) -> str:
        """Append a heading; return its id."""
        self.parts.append(self.heading_html(level, esc(text), text))
        return self.toc[-1][2] if level <= 4 else ""

    def add(self, fragment: str) -> None:
        self.parts.append(fragment)

    # --- images -----------------------------------------------------------------------
    def image_tag(self, path: Path, alt: str) -> str:
        data = path.read_bytes()
        w, h = png_size(data, path)
        self.figures.append(path)
        self.embedded.add(path.resolve())
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        return f'<img src="{uri}" alt="{esc(alt)}" width="{w}" height="{h}">'

    def figure_html(self, path: Path, caption: str) -> str:
        rel = path.relative_to(self.root) if path.is_relative_to(self.root) else path
        return (f"<figure>{self.image_tag(path, caption)}<figcaption>{esc(caption)} "
                f"<code>{esc(rel)}</code></figcaption></figure>")

    def figure(self, path: Path, caption: str) -> None:
        self.parts.append(self.figure_html(path, caption))

    def markdown(self, text: str, base: Path, shift: int) -> None:
        """Render a Markdown file's text; its images (relative to ``base``, inside the reported folder) are embedded."""

        def image(src: str, alt: str) -> str:
            if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", src) or src.startswith("//"):  # not fetched: the page stays offline
                return f'<span class="warn">[image not embedded: {esc(src)}]</span>'
            p = (base / src).resolve()
            if not p.is_file() or not p.is_relative_to(self.root.resolve()):
                self.warnings.append(f"{base / src}: image referenced in Markdown not found in the folder")
                return f'<span class="warn">[missing image: {esc(src)}]</span>'
            return self.image_tag(p, alt or p.name)

        def link(url: str) -> str:
            """A link to a folder of the page or its summary.md (``taylor-adaptive/``) goes to its section, so it works wherever the page is."""
            if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", url) or url.startswith(("#", "/")):
                return url
            p = (base / url.split("#", 1)[0]).resolve()
            if p.name == "summary.md" and p.is_file():  # a folder's summary is rendered in the folder's section
                p = p.parent
            if not p.is_dir():
                return url
            self.folder_links.append((p, url))
            return f"#tvadapt-folder-{len(self.folder_links) - 1}"

        out = markdown.render(text, image=image, heading=self.heading_html, shift=shift, link=link)
        # an image alone in its paragraph is a figure: its alt text becomes the caption
        out = re.sub(r'<p>(<img src="data:[^"]*" alt="([^"]*)"[^>]*>)</p>', r"<figure>\1<figcaption>\2</figcaption></figure>", out)
        self.parts.append(out)

    # --- tables -----------------------------------------------------------------------
    def table(self, header: list[str], rows: list[list], cls: str = "", raw_columns: frozenset = frozenset()) -> None:
        """A table of values (escaped); columns in ``raw_columns`` hold HTML made here."""
        def td(k, v):
            if k in raw_columns:
                return f"<td>{v}</td>"
            num = isinstance(v, (int, float)) and not isinstance(v, bool)
            return f'<td class="num">{esc(fmt(v))}</td>' if num else f"<td>{esc(fmt(v))}</td>"
        head = "".join(f"<th>{esc(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(td(k, v) for k, v in enumerate(r)) + "</tr>" for r in rows)
        c = f' class="{cls}"' if cls else ""
        self.parts.append(f'<div class="table"><table{c}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>')

    def key_values(self, items: list[tuple[str, object]]) -> None:
        """A two-column table; long values (JSON over 300 characters) fold into a details element."""
        rows = []
        for k, v in items:
            text = fmt(v)
            if isinstance(v, (list, dict)) and len(text) > 300:
                cell = (f"<details><summary>{esc(type(v).__name__)} of {len(v)} entries</summary>"
                        f"<pre><code>{esc(json.dumps(v, indent=2))}</code></pre></details>")
            elif isinstance(v, str) and re.fullmatch(r"[0-9a-f]{64}", v):
                cell = f"<code>{esc(v)}</code>"
            else:
                cell = esc(text)
            rows.append(f"<tr><th>{esc(k)}</th><td>{cell}</td></tr>")
        self.parts.append('<div class="table"><table class="kv"><tbody>' + "".join(rows) + "</tbody></table></div>")

    # --- the whole page -----------------------------------------------------------------
    def toc_html(self) -> str:
        """Nested lists of links to the headings of levels 2 to 4 (deeper levels fold into level top + 2)."""
        entries = [(lvl, text, a) for lvl, text, a in self.toc if lvl >= 2]
        if not entries:
            return ""
        top = min(lvl for lvl, _, _ in entries)
        root: list = []
        stack = [(top - 1, root)]
        for lvl, text, a in entries:
            lvl = min(lvl, top + 2)
            while stack[-1][0] >= lvl:
                stack.pop()
            node: tuple[str, str, list] = (text, a, [])
            stack[-1][1].append(node)
            stack.append((lvl, node[2]))

        def ul(nodes) -> str:
            return "<ul>" + "".join(f'<li><a href="#{a}">{esc(t)}</a>{ul(ch) if ch else ""}</li>' for t, a, ch in nodes) + "</ul>"

        return '<nav class="toc"><strong>Contents</strong>' + ul(root) + "</nav>"

    def render(self, title: str, subtitle: str, footer: str) -> str:
        body = "\n".join(self.parts)

        def folder_link(m):
            p, url = self.folder_links[int(m.group(1))]
            return f'href="#{self.folder_ids[p]}"' if p in self.folder_ids else f'href="{esc(url)}"'

        body = re.sub(r'href="#tvadapt-folder-(\d+)"', folder_link, body)
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
                "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\n"
                f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
                f"<h1 id=\"top\">{esc(title)}</h1>\n<p class=\"subtitle\">{subtitle}</p>\n"
                + (f"<section class=\"lead\">{''.join(self.lead)}</section>\n" if self.lead else "")
                + f"{self.toc_html()}\n{body}\n<footer>{footer}</footer>\n</body>\n</html>\n")
