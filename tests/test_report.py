"""``tvadapt report``: the Markdown subset against markdown-it-py, escaping, the page's self-containment, folders, errors."""

import io
import json
import re
import struct
import zlib
from html.parser import HTMLParser

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt._cli import main
from tvadapt.output.report import build
from tvadapt.output.report._markdown import render

SHORT = {"loop.duration": 0.2, "loop.settle_time": 0.1}  # 100 samples at Ts = 2 ms: ~0.1 s a run


# ---------------------------------------------------------------------------------------
# helpers: a PNG written by hand (independent of matplotlib), an HTML structure reader
# ---------------------------------------------------------------------------------------

def png(width=3, height=2) -> bytes:
    """A valid RGB PNG (zlib-compressed scanlines, CRC'd chunks), written from the format's definition."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    raw = b"".join(b"\x00" + bytes([200, 30, 30] * width) for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


class Structure(HTMLParser):
    """Tags and text in document order; whitespace collapsed, table wrappers and presentational attributes dropped."""

    KEEP = {"a": "href", "img": "src"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.items, self.tags, self.attrs = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attrs.append(dict(attrs))
        if tag == "div":
            return
        key = self.KEEP.get(tag)
        self.items.append((tag, dict(attrs).get(key)) if key else (tag,))

    def handle_endtag(self, tag):
        if tag not in ("div", "img", "hr", "br"):  # void elements: "<img />" and "<img>" are the same
            self.items.append(("/" + tag,))

    def handle_data(self, data):
        t = " ".join(data.split())
        if t:
            if self.items and self.items[-1][0] == "#":
                self.items[-1] = ("#", self.items[-1][1] + " " + t)
            else:
                self.items.append(("#", t))


def structure(html):
    p = Structure()
    p.feed(html)
    p.close()
    return p.items


DOCS = {
    "sweep summary": ("# tvadapt sweep\n\n8 runs (ok: 8); swept: control.gains.Lambda; controllers: taylor-adaptive.\n\n"
                      "## Best runs per metric (status ok)\n\n| metric | best | run |\n|---|---|---|\n"
                      "| peak_error_settled_joint1 | 6.339e-05 | 0992e488f6bfb71c |\n| torque_variation_per_s_joint1 | 7646 | f177 |\n"),
    "claims rows": ("| # | claim | verdict |\n|---|:---:|---:|\n| 1 | U >= 1.5\\|ddq_r\\| + 120 | **holds** |\n"
                    "| 2 | `a\\|b` in code | *not-comparable* |\n"),
    "lists": ("Intro line\nwraps here.\n\n- first item with `code`\n- second, **bold** and *em* and _em too_\n"
              "  - nested one\n  - nested two\n- third\n\n1. one\n2. two\n\nAfter.\n"),
    "inline": ("Text with [a link](docs/sweeps.md), an image ![a figure](figures/x.png), snake_case_names kept, "
               "2 * 3 * 4 is arithmetic, a \\*literal star\\* and ``code with ` tick``.\n\n### A third-level heading\n\n"
               "> quoted text\n\n---\n\n```\nfenced <code> & stuff\n  indented\n```\n"),
    "raw html is text": "A <b>bold</b> tag, <script>alert(1)</script> and a & b.\n",
}


@pytest.mark.parametrize("name", sorted(DOCS))
def test_markdown_subset_matches_markdown_it(name):
    """Independent reference: markdown-it-py (CommonMark + tables, raw HTML off) gives the same structure."""
    markdown_it = pytest.importorskip("markdown_it")
    ref = markdown_it.MarkdownIt("commonmark", {"html": False}).enable("table").render(DOCS[name])
    assert structure(render(DOCS[name])) == structure(ref)


def test_markdown_real_files_match_markdown_it(tmp_path):
    """The Markdown tvadapt writes (a real sweep's summary.md, the claims table's layout) against the reference."""
    markdown_it = pytest.importorskip("markdown_it")
    from tvadapt.experiments._claims import to_markdown
    md = markdown_it.MarkdownIt("commonmark", {"html": False}).enable("table")
    claims = [dict(claim="x <= 1.5|q| + 2", where="5.1", paper="a *b*", measured="c_I T^2/2 = 0.0019", verdict="holds", reason="r"),
              dict(claim="<script>x</script>", where="6", paper="p", measured="m", verdict="not-comparable", reason="why", notes_row=3)]
    text = to_markdown(claims)
    assert structure(render(text)) == structure(md.render(text))
    tvadapt.sweep("paper-two-link", grid={"control.gains.Lambda": [20.0, 50.0]}, settings=SHORT, out=tmp_path / "s", workers=1,
                  figures=False, log=io.StringIO())
    text = (tmp_path / "s" / "summary.md").read_text()
    assert structure(render(text)) == structure(md.render(text))


ALLOWED_TAGS = {"p", "h1", "h2", "h3", "h4", "h5", "h6", "ul", "ol", "li", "strong", "em", "code", "pre", "a", "img",
                "table", "thead", "tbody", "tr", "th", "td", "div", "blockquote", "hr"}


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(list("ab <>&\"'=/*_`|[]()!#-:\\\n") + ["script", "javascript:", "onerror", "img", "1. ", "| --- |"]),
                max_size=40).map("".join))
def test_no_input_becomes_markup(text):
    """Property: whatever the text, the only tags are the subset's, no attribute is an event handler, links are safe."""
    p = Structure()
    p.feed(render(text))
    assert set(p.tags) <= ALLOWED_TAGS, p.tags
    for attrs in p.attrs:
        assert not any(k.startswith("on") for k in attrs), attrs
        assert not str(attrs.get("href", "")).strip().lower().startswith(("javascript:", "data:")), attrs


def test_character_references_shown_as_written():
    """The one deliberate difference from CommonMark: ``&amp;`` is text, not a character reference."""
    assert render("a &amp; b") == "<p>a &amp;amp; b</p>"


def test_escaping_and_unsafe_links():
    out = render("A scenario named <script>alert(1)</script> & [click](javascript:alert(1)) and [ok](https://example.org)")
    assert "<script" not in out and "&lt;script&gt;alert(1)&lt;/script&gt;" in out and "&amp;" in out
    assert "javascript:" not in out  # the unsafe link is its text only
    assert '<a href="https://example.org">ok</a>' in out


def test_headings_shift_and_ids():
    seen = []
    out = render("# Top\n## Sub *x*\n", heading=lambda lvl, inner, text: seen.append((lvl, inner, text)) or f"<h{lvl}>", shift=1)
    assert seen == [(2, "Top", "Top"), (3, "Sub <em>x</em>", "Sub x")] and out.count("<h") == 2


# ---------------------------------------------------------------------------------------
# the page
# ---------------------------------------------------------------------------------------

def plain_folder(tmp_path, name="<script>window.pwned=1</script>"):
    d = tmp_path / "plain"
    (d / "figures").mkdir(parents=True)
    (d / "figures" / "a.png").write_bytes(png(3, 2))
    (d / "figures" / "b.png").write_bytes(png(5, 4))
    (d / "summary.md").write_text(f"# Runs of {name}\n\n![the first](figures/a.png)\n\n- one\n- two\n")
    return d


def self_contained(html):
    """Every resource the page names is a data: URI; no script, no external style sheet or font."""
    p = Structure()
    p.feed(html)
    for tag, attrs in zip(p.tags, p.attrs, strict=True):
        for k in ("src", "srcset", "data", "poster"):
            if k in attrs:
                assert attrs[k].startswith("data:image/png;base64,"), (tag, attrs[k][:40])
        if tag == "a":
            assert attrs.get("href", "").startswith("#") or not re.match(r"^[a-z]+:", attrs.get("href", "")), attrs
    assert "script" not in p.tags and "link" not in p.tags and "iframe" not in p.tags
    style = re.search(r"<style>(.*?)</style>", html, re.S).group(1)
    assert "url(" not in style and "@import" not in style and "@font-face" not in style


def test_plain_folder_page(tmp_path):
    d = plain_folder(tmp_path)
    html, page = build(d)
    self_contained(html)
    assert [p.name for p in page.figures] == ["a.png", "b.png"]  # a.png in the summary, b.png in the gallery: each once
    assert html.count("<img ") == 2 and 'width="5" height="4"' in html
    assert "<figcaption>the first</figcaption>" in html  # an image alone in a paragraph is a figure with its alt as caption
    assert "&lt;script&gt;window.pwned=1&lt;/script&gt;" in html and "<script>window.pwned" not in html
    ids = set(re.findall(r' id="([^"]+)"', html))
    links = re.findall(r'<nav class="toc">.*?</nav>', html, re.S)[0]
    targets = re.findall(r'href="#([^"]+)"', links)
    assert targets and set(targets) <= ids


def test_links_to_sub_folders_go_to_their_sections(tmp_path):
    d = plain_folder(tmp_path)
    (d / "sub").mkdir()
    (d / "sub" / "summary.md").write_text("# The sub-folder\n")
    (d / "summary.md").write_text("# Top\n\n[the sub-folder](sub/), [its summary](sub/summary.md), [a file](notes.txt), "
                                  "[missing](gone/)\n")
    html, _ = build(d)
    anchor = re.search(r'<h2 id="([^"]+)">Folder: sub</h2>', html).group(1)
    body = html.split("</nav>", 1)[1]  # past the table of contents, which links to it too
    assert body.count(f'<a href="#{anchor}">') == 2
    assert '<a href="notes.txt">a file</a>' in html and '<a href="gone/">missing</a>' in html


def test_report_writes_atomically_and_cli(tmp_path, capsys):
    d = plain_folder(tmp_path)
    assert main(["report", str(d)]) == 0
    assert (d / "report.html").is_file() and not list(d.glob(".*.tmp"))
    assert main(["report", str(d), "--out", str(tmp_path / "x" / "page.html")]) == 0
    assert (tmp_path / "x" / "page.html").read_text() .startswith("<!DOCTYPE html>")


def test_tune_folder(tmp_path):
    """A tune folder laid out as `tvadapt tune` writes it: manifest (definition with the search space, objective column,
    best trial), trials.csv with a feasibility column and a CRC, best.toml, summary.md."""
    d = tmp_path / "tune"
    d.mkdir()
    (d / "tune.json").write_text(json.dumps({
        "tvadapt_tune": 1, "definition": {"controller": "taylor-adaptive", "objective": "peak_error_settled[0]", "budget": 4,
                                          "space": [{"name": "Kv[0]", "lo": 116.0, "hi": 11600.0, "scale": "log"}]},
        "objective_column": "peak_error_settled_joint1", "history": [[0, 0, 1.0, False]] * 40,
        "best": {"trial": 1, "values": {"Kv[0]": 1160.0}, "metrics": {"peak_error_settled_joint1": 2.4e-4}}}))
    (d / "trials.csv").write_text("run_id,trial,generation,Kv[0],peak_error_settled_joint1,feasible,infeasible,crc32\n"
                                  "a,0,0,900.0,0.00031,true,,abcd1234\n"
                                  "b,1,0,1160.0,0.00024,true,,abcd1234\n"
                                  "c,2,0,1500.0,0.00001,false,joint 1 command 300 > 240 N m,abcd1234\n"
                                  "d,3,0,1300.0,0.00029,true,,abcd1234\n")
    (d / "best.toml").write_text('name = "paper-two-link"\n[control.gains]\nKv = [1160.0]\n')
    (d / "summary.md").write_text("# Tuning\n\nThe comparison.\n")
    html, page = build(d)
    self_contained(html)
    assert "values.Kv[0]" in html and "Kv = [1160.0]" in html and "crc32" not in html
    assert "4 trials in <code>trials.csv</code>, 3 feasible" in html
    trials = html.split('id="trials">')[1]
    body = trials.split("</table>")[0]
    # the feasible trials, smallest objective first; the infeasible one (smaller, but over the torque limit) is left out
    assert re.findall(r"<tr><td class=\"num\">(\d)</td>", body) == ["1", "3", "0"]
    # statistics over the feasible trials: 3 values, min 2.4e-4, median 2.9e-4, max 3.1e-4
    assert ('<td>feasible trials</td><td>peak_error_settled_joint1</td><td class="num">3</td><td class="num">0.00024</td>'
            '<td class="num">0.00029</td><td class="num">0.00031</td>') in trials
    assert "list of 40 entries" in html  # the long history folds away


def test_real_tune_folder(tmp_path):
    """A folder `tvadapt.tune` wrote: the best trial's gains from tune.json and its trial count are on the page."""
    from tvadapt.experiments.tuning import tune
    from tvadapt.output.report._page import esc, fmt
    m = tune("paper-single-link", "taylor-adaptive", budget=10, population=5, out=tmp_path / "t",
             settings=[f"{k}={v}" for k, v in SHORT.items()], figures=False, log=io.StringIO())
    html, _ = build(tmp_path / "t")
    self_contained(html)
    for name, value in m["best"]["values"].items():
        assert f"<tr><th>values.{esc(name)}</th><td>{esc(fmt(value))}</td></tr>" in html, name
    assert f"{m['trials']} trials in <code>trials.csv</code>" in html and "best.toml" in html


def test_sweep_table_first_rows_and_statistics(tmp_path):
    """A sweep of 24 runs: the page shows the first 20 rows and statistics that agree with pandas on runs.csv."""
    import pandas as pd
    frame = tvadapt.sweep("paper-two-link", grid={"control.gains.Lambda": [20.0, 30.0, 40.0, 50.0, 60.0, 70.0],
                                                  "control.gains.Kv": [[600.0], [800.0], [1000.0], [1160.0]]},
                          settings=SHORT, out=tmp_path / "s", workers=1, figures=False, log=io.StringIO())
    assert len(frame) == 24
    html, _ = build(tmp_path / "s")
    table = html.split('id="the-sweep-s-table">')[1]
    first = table.split("</table>")[0]
    assert first.count("<tr>") == 1 + 20  # header + the first 20 runs
    csv = pd.read_csv(tmp_path / "s" / "runs.csv")
    col = csv["peak_error_settled_joint1"]
    stats = table.split("</table>")[1]
    row = re.search(r"<td>taylor-adaptive</td><td>peak_error_settled_joint1</td><td class=\"num\">(\d+)</td>"
                    r"<td class=\"num\">([^<]+)</td><td class=\"num\">([^<]+)</td><td class=\"num\">([^<]+)</td>", stats)
    assert row, stats[:500]
    assert int(row.group(1)) == 24
    assert [float(row.group(k)) for k in (2, 3, 4)] == pytest.approx([col.min(), col.median(), col.max()], rel=5e-4)  # printed to 4 digits


# ---------------------------------------------------------------------------------------
# unknown and broken folders: one line naming the path and what was expected
# ---------------------------------------------------------------------------------------

def one_line_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tvadapt: error: ") and "Traceback" not in err
    return err


def test_missing_and_empty_folders(tmp_path, capsys):
    err = one_line_error(["report", str(tmp_path / "nope")], capsys)
    assert "nope: no such folder" in err and "claims.json" in err and "sweep.json" in err
    (tmp_path / "empty").mkdir()
    err = one_line_error(["report", str(tmp_path / "empty")], capsys)
    assert "empty: nothing to report" in err
    (tmp_path / "f.txt").write_text("x")
    assert "not a folder" in one_line_error(["report", str(tmp_path / "f.txt")], capsys)


def test_broken_folders(tmp_path, capsys):
    s = tmp_path / "s"
    s.mkdir()
    (s / "sweep.json").write_text("{not json")
    err = one_line_error(["report", str(s)], capsys)
    assert f"{s / 'sweep.json'}: cannot read the sweep manifest" in err and "expected" in err
    (s / "sweep.json").write_text(json.dumps({"definition": {}, "columns": []}))
    assert f"{s / 'runs.csv'}: missing" in one_line_error(["report", str(s)], capsys)
    r = tmp_path / "r"
    r.mkdir()
    (r / "claims.json").write_text(json.dumps({"claim": 1}))
    assert "not a claims table" in one_line_error(["report", str(r)], capsys)
    d = plain_folder(tmp_path)
    (d / "figures" / "b.png").write_bytes(png()[:20])  # cut short
    assert f"{d / 'figures' / 'b.png'}: not a PNG image" in one_line_error(["report", str(d)], capsys)


def test_the_title_says_what_the_folder_holds(tmp_path):
    """From the manifest (written here as each command writes its fields), never the folder's name where there is one."""
    from tvadapt.output.report._folders import PAPER, page_title

    def folder(name, manifest_name=None, manifest=None):
        d = tmp_path / name
        d.mkdir()
        if manifest_name:
            (d / manifest_name).write_text(json.dumps(manifest))
        return d

    assert page_title(folder("out", "claims.json", [])) == f"Reproduction of \u201c{PAPER}\u201d"
    assert page_title(folder("s1", "sweep.json", {"definition": {"grid": {"control.gains.Kv": [1, 2]},
                                                                   "random": {"loop.delay": {"lo": 0, "hi": 2}}}})) \
        == "Sweep over control.gains.Kv, loop.delay"
    assert page_title(folder("t1", "tune.json", {"compare": ["taylor-adaptive", "pd-ff"], "scenario": "paper-single-link"})) \
        == "Tuning of taylor-adaptive, pd-ff on paper-single-link"
    assert page_title(folder("t2", "tune.json", {"definition": {"controller": "robust"}})) == "Tuning of robust"
    assert page_title(folder("st", "study.json", {"variants": {"single-link": {}, "two-link": {}}})) \
        == "Study of the interval T, the orders p and r and the boundary rule (single-link, two-link)"
    assert page_title(folder("plain")) == "Results in plain"
    assert page_title(folder("bad", "sweep.json", None)) == "Sweep: bad"  # a damaged manifest: its section says so
