"""cinav.report.html: the index.html of ``cinav reproduce``, built from fake chapters."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from cinav import DatasetError
from cinav.io import atomic as atomic_mod
from cinav.report import ChapterResult, run_reproduce
from cinav.report.html import markdown_to_html

PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 16  # only the page's links are checked here

TABLE = (
    "| method | ours | thesis mean |\n|---|---:|---:|\n| es | 0.25 | 2952 |\n| besl | 0.5 | 9300 |"
)


class _Page(HTMLParser):
    """The tags of a page, with attributes, and its visible text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)

    def find(self, tag: str) -> list[dict[str, str | None]]:
        return [attrs for t, attrs in self.tags if t == tag]


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def _figures_chapter(*, seed, quick):
    return ChapterResult(
        name="figs",
        title="Chapter with figures",
        results={"x": 1},
        summary_md=f"## Figures (own heading)\n\n### Table 1\n\n{TABLE}\n\n"
        "![walk.png](walk.png)\n\n![map.png](map.png)",
        config={"seed": seed, "quick": quick, "frames": 12},
        figures={"walk.png": PNG, "map.png": PNG},
        data_note="simulated rooms, not the thesis's recorded walk",
    )


def _plain_chapter(*, seed, quick):
    return ChapterResult("plain", "Plain chapter", {"y": 2}, f"Some text.\n\n{TABLE}")


def _failing_chapter(*, seed, quick):
    raise DatasetError("frame 3 <script>alert('x')</script> & more")


def _hostile_chapter(*, seed, quick):
    return ChapterResult(
        "hostile",
        "Title <script>alert(1)</script>",
        {"z": 3},
        "<script>alert(2)</script>\n\n<img src=x onerror=alert(3)>\n\n[x](javascript:alert(4))",
        config={"note": "</pre><script>alert(5)</script>"},
        data_note="<b>bold</b> & <script>alert(6)</script>",
    )


@pytest.fixture
def report(tmp_path):
    out = tmp_path / "out"
    chapters = {
        "figs": _figures_chapter,
        "plain": _plain_chapter,
        "broken": _failing_chapter,
        "hostile": _hostile_chapter,
    }
    res = run_reproduce(out, seed=5, quick=True, chapters=chapters)
    return res, _parse(out / "index.html")


def test_index_lists_every_chapter_and_the_run(report):
    res, page = report
    assert res.index_path == res.out_dir / "index.html"
    text = "".join(page.text)
    sections = [a["id"] for a in page.find("section")]
    assert sections == ["chapter-figs", "chapter-plain", "chapter-broken", "chapter-hostile"]
    toc = [a["href"] for a in page.find("a") if (a.get("href") or "").startswith("#chapter-")]
    assert toc == [f"#{s}" for s in sections]
    for title in ("Chapter with figures", "Plain chapter", "broken"):
        assert title in text
    import cinav

    assert f"cinav{cinav.__version__}" in text.replace("\n", "")
    assert "seed5" in text.replace("\n", "") and "quickyes" in text.replace("\n", "")
    assert res.timestamp in text
    assert "failed chaptersbroken" in text.replace("\n", "")
    assert "completeyes" in text.replace("\n", "")
    assert "datanone" in text.replace("\n", "") and "jobs1" in text.replace("\n", "")
    from importlib.metadata import version

    assert f"scipy {version('scipy')}" in text  # the packages used, with their versions
    assert re.search(r"ok in \d+\.\d s", text)


def test_tables_are_html_and_thesis_columns_are_marked(report):
    _, page = report
    assert len(page.find("table")) == 2
    ths = page.find("th")
    marked = [a for a in ths if "thesis" in (a.get("class") or "").split()]
    assert len(marked) == 2  # the "thesis mean" header of each table, and no other
    tds = [a for a in page.find("td") if "thesis" in (a.get("class") or "").split()]
    assert len(tds) == 4  # two rows in each table
    # The chapter's own heading is not repeated as a second section title, and is demoted.
    assert page.find("h1") == [{}]
    text = "".join(page.text)
    assert "Figures (own heading)" in text
    assert "Table 1" in text


def test_images_point_at_the_chapter_folder_and_exist(report):
    res, page = report
    srcs = [a["src"] for a in page.find("img")]
    assert srcs == ["figs/walk.png", "figs/map.png"]
    for src in srcs:
        assert (res.out_dir / src).read_bytes() == PNG


def test_failed_chapter_shows_its_error_escaped(report, tmp_path):
    _, page = report
    text = "".join(page.text)
    assert "DatasetError: frame 3 <script>alert('x')</script> & more" in text  # as text
    html = (tmp_path / "out" / "index.html").read_text()
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; more" in html
    assert "Traceback" in html  # in a <details> block
    assert 'class="status status-failed"' in html


def test_no_markup_injection_from_chapter_text(report, tmp_path):
    _, page = report
    html = (tmp_path / "out" / "index.html").read_text()
    assert page.find("script") == []
    assert "<script" not in html.lower()
    assert "onerror" not in [k for _, attrs in page.tags for k in attrs]
    assert not [a for a in page.find("a") if "javascript" in (a.get("href") or "")]
    assert [t for t, _ in page.tags].count("b") == 0  # the data note's <b> is text
    text = "".join(page.text)
    assert "Title <script>alert(1)</script>" in text
    assert "Data differ from the thesis: <b>bold</b> & <script>alert(6)</script>" in text


def test_data_note_banner_and_config(report):
    _, page = report
    text = "".join(page.text)
    assert "Data differ from the thesis: simulated rooms, not the thesis's recorded walk" in text
    assert text.count("Data differ from the thesis") == 2  # figs and hostile only
    notes = [a for a in page.find("p") if a.get("class") == "data-note"]
    assert len(notes) == 2
    assert len(page.find("details")) >= 3  # figs' config, hostile's config, broken's traceback
    assert '"frames": 12' in text


def test_index_is_written_atomically_and_kept_valid_after_a_crash(tmp_path):
    out = tmp_path / "out"
    seen = {}

    def second(*, seed, quick):
        seen["html"] = (out / "index.html").read_text()
        raise KeyboardInterrupt  # the run dies here

    with pytest.raises(KeyboardInterrupt):
        run_reproduce(out, chapters={"first": _plain_chapter, "second": second})
    assert "Plain chapter" in seen["html"]
    html = (out / "index.html").read_text()
    assert html.rstrip().endswith("</html>")
    assert "This run has not finished." in html
    assert 'class="status status-running"' in html
    assert "completeno" in "".join(_parse(out / "index.html").text).replace("\n", "")
    assert not list(out.rglob("*.tmp"))


def test_every_top_level_write_goes_through_the_atomic_writer(tmp_path, monkeypatch):
    written = []
    real = atomic_mod.atomic_write_bytes

    def spy(path, data):
        written.append(Path(path).relative_to(out).as_posix())
        return real(path, data)

    out = tmp_path / "o"
    monkeypatch.setattr(atomic_mod, "atomic_write_bytes", spy)
    run_reproduce(out, chapters={"a": _plain_chapter, "b": _plain_chapter})
    # At the start, at the start and the end of each chapter, and at the end of the run:
    # each time with results.json and summary.md, in that order.
    top = [name for name in written if "/" not in name]
    assert top == ["results.json", "summary.md", "index.html"] * 6
    assert not list(out.rglob("*.tmp"))
    doc = json.loads((out / "results.json").read_text())
    assert doc["complete"] is True


def test_markdown_to_html_rebases_only_relative_urls():
    out = markdown_to_html(
        "![a](a.png) ![b](sub/b.png) ![c](/abs.png) ![d](https://x.org/d.png) [e](#top)",
        base="ch",
    )
    srcs = re.findall(r'src="([^"]*)"', out)
    assert srcs == ["ch/a.png", "ch/sub/b.png", "/abs.png", "https://x.org/d.png"]
    assert 'href="#top"' in out


def test_markdown_headings_are_shifted_under_the_section():
    out = markdown_to_html("# a\n\n## b\n\n#### c", heading_level=3)
    assert re.findall(r"<(h\d)>", out) == ["h3", "h4", "h6"]
    assert re.findall(r"<(h\d)>", markdown_to_html("## a\n\n###### b")) == ["h3", "h6"]


def test_a_leading_sub_section_heading_is_kept(tmp_path):
    def chapter(*, seed, quick):
        return ChapterResult("s", "Sections", {}, "### One\n\ntext\n\n### Two\n\nmore")

    run_reproduce(tmp_path, chapters={"s": chapter})
    html = (tmp_path / "index.html").read_text()
    assert "<h3>One</h3>" in html and "<h3>Two</h3>" in html
    assert 'class="subtitle"' not in html


def test_cli_draws_a_progress_bar_on_a_terminal_and_names_the_page(tmp_path, monkeypatch):
    import io

    from rich.console import Console

    from cinav.cli import main
    from cinav.cli import reproduce as cli_reproduce
    from cinav.report import reproduce as reproduce_mod

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=120, color_system=None)
    monkeypatch.setattr(cli_reproduce, "_console", lambda: console)
    monkeypatch.setattr(
        reproduce_mod, "CHAPTERS", {"plain": _plain_chapter, "broken": _failing_chapter}
    )
    assert main(["reproduce", "--out", str(tmp_path / "o")]) == 1
    text = buf.getvalue()
    assert re.search(r"plain: ok \(\d+\.\d s\)", text)
    assert "broken: failed: DatasetError" in text
    assert "0/2" in text and "1/2" in text  # the bar over the chapters was drawn
    assert "running ..." not in text  # the bar, not the plain-log lines
    assert f"report:  {tmp_path / 'o' / 'index.html'}" in text.replace("\n", "")
