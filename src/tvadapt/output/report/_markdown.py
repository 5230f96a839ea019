"""The Markdown subset that tvadapt's folders write, rendered to HTML with everything escaped.

Why our own renderer rather than a library: the subset is the one tvadapt itself writes
(``summary.md``, ``claims.md``; docs/report.md lists it) and is small: ATX headings, paragraphs,
bullet and numbered lists (nested by indentation), pipe tables, fenced code, block quotes,
horizontal rules; inline ``**strong**``, ``*em*`` / ``_em_``, ```code```, links and images by
relative path, backslash escapes. Python-Markdown passes raw HTML through (it has had no safe
mode since 3.0), so a scenario named ``<script>`` would run; markdown-it-py escapes it but would
be a new core dependency for a core command. Here no input character reaches the page
unescaped: text is escaped before any markup is recognised, so raw HTML always shows as text
(and so do character references: ``&amp;`` shows as written, where CommonMark would decode it).
The tests compare the output's structure with markdown-it-py's (CommonMark plus tables, raw
HTML off) on documents of this subset.

Images are not read here: the caller's ``image(src, alt)`` returns the HTML for one (the report
embeds it as a data URI); headings go through ``heading(level, inner_html, text)`` so that the
caller can give them ids and list them in a table of contents.
"""

from __future__ import annotations

import html
import re
from collections.abc import Callable

_HEADING = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})\s*([\w+-]*)\s*$")
_BULLET = re.compile(r"^( {0,3})([-*+])[ \t]+(.*)$")
_ORDERED = re.compile(r"^( {0,3})(\d{1,9})[.)][ \t]+(.*)$")
_RULE = re.compile(r"^ {0,3}([-*_])(?:[ \t]*\1){2,}[ \t]*$")
_TABLE_SEP = re.compile(r"^ {0,3}\|?[ \t]*:?-+:?[ \t]*(\|[ \t]*:?-+:?[ \t]*)*\|?[ \t]*$")
_QUOTE = re.compile(r"^ {0,3}> ?(.*)$")

# placeholders for code spans and escaped characters while the rest of a line is marked up
# (characters of Unicode's private-use area, removed from the input first)
_PH = "\ue000"
_PH_END = "\ue001"
_PRIVATE = re.compile("[\ue000\ue001]")
_ESCAPABLE = set("\\`*_{}[]()#+-.!|<>~\"'")


def _default_image(src: str, alt: str) -> str:
    return f'<img src="{html.escape(src, quote=True)}" alt="{html.escape(alt, quote=True)}">'


def _default_heading(level: int, inner: str, text: str) -> str:
    return f"<h{level}>{inner}</h{level}>"


def _safe_href(url: str) -> bool:
    """Relative links, fragments, http(s) and mailto; never ``javascript:`` or ``data:``."""
    scheme = re.match(r"^\s*([A-Za-z][A-Za-z0-9+.-]*):", url)
    return scheme is None or scheme.group(1).lower() in ("http", "https", "mailto")


class _Inline:
    """Inline markup of one block's text: code spans and escapes first, then HTML escaping, then markup."""

    def __init__(self, image: Callable[[str, str], str], link: Callable[[str], str]):
        self.image, self.link = image, link

    def __call__(self, text: str) -> str:
        saved: list[str] = []

        def keep(fragment: str) -> str:
            saved.append(fragment)
            return f"{_PH}{len(saved) - 1}{_PH_END}"

        text = _PRIVATE.sub("", text)
        out, i = [], 0
        while i < len(text):  # code spans (CommonMark: a run of n backticks closes with n backticks)
            ch = text[i]
            if ch == "\\" and i + 1 < len(text) and text[i + 1] in _ESCAPABLE:
                out.append(keep(html.escape(text[i + 1])))
                i += 2
                continue
            if ch == "`":
                n = len(text[i:]) - len(text[i:].lstrip("`"))
                run = text[i:i + n]
                m = re.compile(rf"(?<!`){re.escape(run)}(?!`)").search(text, i + n)
                if m:
                    code = text[i + n:m.start()].replace("\n", " ")
                    if code.strip() and code.startswith(" ") and code.endswith(" "):
                        code = code[1:-1]
                    out.append(keep(f"<code>{html.escape(code)}</code>"))
                    i = m.end()
                    continue
                out.append(run)
                i += n
                continue
            out.append(ch)
            i += 1
        s = html.escape("".join(out), quote=True)
        s = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", lambda m: keep(self.image(html.unescape(self._restore(m.group(2), saved)),
                                                                            html.unescape(self._plain(m.group(1), saved)))), s)
        s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", lambda m: self._link(m.group(1), m.group(2), saved), s)
        s = re.sub(r"\*\*(?!\s)(.+?)(?<!\s)\*\*", r"<strong>\1</strong>", s)
        s = re.sub(r"(?<![\w])__(?!\s)(.+?)(?<!\s)__(?![\w])", r"<strong>\1</strong>", s)
        s = re.sub(r"(?<![\w*])\*(?![\s*])(.+?)(?<![\s*])\*(?![\w*])", r"<em>\1</em>", s)
        s = re.sub(r"(?<![\w])_(?![\s_])(.+?)(?<![\s_])_(?![\w])", r"<em>\1</em>", s)
        return self._restore(s, saved)

    @staticmethod
    def _restore(s: str, saved: list[str]) -> str:
        for _ in range(3):  # a link's text may hold a code span: placeholders nest at most this deep
            s = re.sub(f"{_PH}(\\d+){_PH_END}", lambda m: saved[int(m.group(1))], s)
        return s

    def _plain(self, s: str, saved: list[str]) -> str:
        return re.sub(r"<[^>]*>", "", self._restore(s, saved))

    def _link(self, label: str, href: str, saved: list[str]) -> str:
        url = html.unescape(self._restore(href, saved))
        if not _safe_href(url):
            return label
        return f'<a href="{html.escape(self.link(url), quote=True)}">{label}</a>'


def _cells(line: str) -> list[str]:
    """A table row's cells: split on every ``|`` not escaped (as GFM: a code span does not protect one)."""
    s = line.strip()
    if s.startswith("|"):
        s = s[1:]
    if s.endswith("|") and not s.endswith("\\|"):
        s = s[:-1]
    cells, cur, i = [], [], 0
    while i < len(s):
        ch = s[i]
        if ch == "\\" and i + 1 < len(s) and s[i + 1] == "|":
            cur.append("|")  # GFM: the escape is removed before inline parsing, code spans included
            i += 2
            continue
        if ch == "|":
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(ch)
        i += 1
    cells.append("".join(cur).strip())
    return cells


def _align(sep: str) -> str | None:
    sep = sep.strip()
    left, right = sep.startswith(":"), sep.endswith(":")
    return "center" if left and right else "right" if right else "left" if left else None


class _Blocks:
    def __init__(self, inline: _Inline, heading: Callable[[int, str, str], str], shift: int):
        self.inline, self.heading, self.shift = inline, heading, shift

    def render(self, lines: list[str]) -> list[str]:
        out: list[str] = []
        i = 0
        para: list[str] = []

        def flush():
            if para:
                out.append(f"<p>{self.inline(chr(10).join(x.strip() for x in para))}</p>")
                para.clear()

        while i < len(lines):
            line = lines[i]
            if not line.strip():
                flush()
                i += 1
                continue
            m = _FENCE.match(line)
            if m:
                flush()
                fence, j, body = m.group(1), i + 1, []
                while j < len(lines) and not (lines[j].strip().startswith(fence[0] * len(fence)) and not lines[j].strip().strip(fence[0])):
                    body.append(lines[j])
                    j += 1
                out.append(f"<pre><code>{html.escape(chr(10).join(body))}</code></pre>")
                i = j + 1
                continue
            m = _HEADING.match(line)
            if m:
                flush()
                level = min(6, len(m.group(1)) + self.shift)
                text = m.group(2) or ""
                inner = self.inline(text)
                out.append(self.heading(level, inner, html.unescape(re.sub(r"<[^>]*>", "", inner))))
                i += 1
                continue
            if "|" in line and i + 1 < len(lines) and _TABLE_SEP.match(lines[i + 1]) and "-" in lines[i + 1] and not para:
                i = self._table(lines, i, out)
                continue
            if _RULE.match(line) and not para:
                out.append("<hr>")
                i += 1
                continue
            if _QUOTE.match(line) and not para:
                body = []
                while i < len(lines) and lines[i].strip() and (quoted := _QUOTE.match(lines[i])):
                    body.append(quoted.group(1))
                    i += 1
                out.append("<blockquote>" + "".join(self.render(body)) + "</blockquote>")
                continue
            if (_BULLET.match(line) or _ORDERED.match(line)) and not (para and _ORDERED.match(line) and not line.lstrip().startswith("1")):
                flush()
                i = self._list(lines, i, out)
                continue
            para.append(line)
            i += 1
        flush()
        return out

    def _table(self, lines: list[str], i: int, out: list[str]) -> int:
        head = _cells(lines[i])
        aligns = [_align(c) for c in _cells(lines[i + 1])]
        if len(aligns) != len(head):  # not a table after all (CommonMark: the counts must agree)
            out.append(f"<p>{self.inline(lines[i].strip())}</p>")
            return i + 1

        def cell(tag, text, k):
            a = aligns[k] if k < len(aligns) else None
            style = f' style="text-align:{a}"' if a else ""
            return f"<{tag}{style}>{self.inline(text)}</{tag}>"

        rows = ["<thead><tr>" + "".join(cell("th", c, k) for k, c in enumerate(head)) + "</tr></thead>"]
        j = i + 2
        body = []
        while j < len(lines) and lines[j].strip() and "|" in lines[j]:
            cells = (_cells(lines[j]) + [""] * len(head))[:len(head)]
            body.append("<tr>" + "".join(cell("td", c, k) for k, c in enumerate(cells)) + "</tr>")
            j += 1
        if body:
            rows.append("<tbody>" + "".join(body) + "</tbody>")
        out.append('<div class="table"><table>' + "".join(rows) + "</table></div>")
        return j

    def _list(self, lines: list[str], i: int, out: list[str]) -> int:
        first = _BULLET.match(lines[i]) or _ORDERED.match(lines[i])
        assert first is not None  # called on a list item's line
        ordered = _BULLET.match(lines[i]) is None
        indent = len(first.group(1))
        items: list[list[str]] = []
        loose = False
        start = int(first.group(2)) if ordered else 1
        j = i
        while j < len(lines):
            line = lines[j]
            m = (_ORDERED if ordered else _BULLET).match(line)
            if m and len(m.group(1)) == indent:
                items.append([m.group(3)])
                j += 1
                continue
            if not line.strip():
                # a blank line ends the list unless the next line continues it (indented or another item)
                k = j + 1
                if k < len(lines) and lines[k].strip() and (len(lines[k]) - len(lines[k].lstrip()) > indent
                                                             or ((_ORDERED if ordered else _BULLET).match(lines[k])
                                                                 and len(lines[k]) - len(lines[k].lstrip()) == indent)):
                    items[-1].append("")
                    loose = True
                    j += 1
                    continue
                break
            lead = len(line) - len(line.lstrip())
            if lead > indent:  # continuation or a nested block, de-indented to the item's content
                items[-1].append(line[min(lead, indent + 2):] if lead >= indent + 2 else line.lstrip())
                j += 1
                continue
            if _BULLET.match(line) or _ORDERED.match(line) or _HEADING.match(line) or _FENCE.match(line):
                break
            items[-1].append(line.strip())  # a lazy continuation line of the item's paragraph
            j += 1
        tag = "ol" if ordered else "ul"
        attr = f' start="{start}"' if ordered and start != 1 else ""
        parts = []
        for item in items:
            blocks = self.render(item)
            if not loose and blocks and blocks[0].startswith("<p>"):  # a tight list: no <p> around the text
                blocks[0] = blocks[0][3:-4]
            parts.append("<li>" + "".join(blocks) + "</li>")
        out.append(f"<{tag}{attr}>" + "".join(parts) + f"</{tag}>")
        return j


def render(text: str, image: Callable[[str, str], str] | None = None,
           heading: Callable[[int, str, str], str] | None = None, shift: int = 0, link: Callable[[str], str] | None = None) -> str:
    """HTML of the Markdown ``text`` (the subset above); ``shift`` lowers every heading by that many levels;
    ``link(url)`` may rewrite a (safe) link's target."""
    blocks = _Blocks(_Inline(image or _default_image, link or (lambda url: url)), heading or _default_heading, shift)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").replace("\t", "    ").split("\n")
    return "\n".join(blocks.render(lines))
