"""The readable page of ``cinav reproduce``: ``index.html`` from a :class:`ReproduceResult`.

One self-contained page (inline CSS, no scripts, nothing fetched from the network): a header
with the run (versions, seed, quick, data root, jobs, start time, complete or not, failed
chapters), a table of contents, then one section per chapter with its status, seconds, data
note, its Markdown summary rendered to HTML, and its config. The figures stay beside each
chapter's results (``<chapter>/<name>.png``) and the page links them there.

Markdown is rendered by :mod:`markdown_it` in CommonMark mode with tables and with raw HTML
off, so a chapter's text (or an error message) can never inject markup into the page.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping
from html import escape
from typing import Any
from urllib.parse import quote

from markdown_it import MarkdownIt
from markdown_it.token import Token

from cinav.io.atomic import to_jsonable
from cinav.report.chapter import ChapterRun, ReproduceResult

__all__ = ["markdown_to_html", "render_index"]

_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")

_CSS = """
:root { --fg: #1d2330; --muted: #5b6475; --line: #d5dae3; --ok: #1e7b34; --bad: #b3261e;
        --thesis: #fff4d6; --thesis-line: #e0b84f; --note: #eef4ff; --note-line: #5a7fd6; }
* { box-sizing: border-box; }
body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
       max-width: 1200px; margin: 0 auto; padding: 1.5rem; }
h1 { margin: 0 0 .5rem; } h2 { margin-top: 2.5rem; border-bottom: 2px solid var(--line); }
code, pre { font: 13px/1.4 ui-monospace, "DejaVu Sans Mono", monospace; }
pre { background: #f5f6f8; padding: .75rem; overflow-x: auto; border-radius: 4px; }
table { border-collapse: collapse; margin: .75rem 0; font-size: 14px; display: block;
        overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid var(--line); padding: .25rem .55rem; vertical-align: top; }
th { background: #eef0f4; } tbody tr:nth-child(even) td { background: #fafbfc; }
th.thesis, td.thesis, tbody tr:nth-child(even) td.thesis { background: var(--thesis); }
th.thesis { border-bottom: 2px solid var(--thesis-line); }
img { max-width: 100%; height: auto; border: 1px solid var(--line); }
.run dt { float: left; clear: left; width: 9rem; color: var(--muted); }
.run dd { margin: 0 0 0 9.5rem; }
.status { font-weight: 600; padding: 0 .4rem; border-radius: 3px; }
.status-ok { color: var(--ok); } .status-failed { color: var(--bad); }
.status-running, .status-pending { color: var(--muted); }
.meta, .subtitle { color: var(--muted); margin-top: -.25rem; }
.data-note { background: var(--note); border-left: 4px solid var(--note-line);
             padding: .5rem .75rem; }
.error { background: #fdecea; border-left: 4px solid var(--bad); }
.incomplete { color: var(--bad); font-weight: 600; }
details { margin: .75rem 0; } summary { cursor: pointer; color: var(--muted); }
"""


def _renderer() -> MarkdownIt:
    return MarkdownIt("commonmark", {"html": False}).enable("table")


def markdown_to_html(text: str, *, base: str = "", heading_level: int = 3) -> str:
    """Render one chapter's Markdown summary to an HTML fragment.

    Parameters
    ----------
    text : str
        CommonMark with GitHub-style tables; raw HTML in it is shown as text.
    base : str, default ""
        Folder prefixed to relative image sources and link targets (``"lattice"`` turns
        ``![a.png](a.png)`` into ``<img src="lattice/a.png">``); absolute URLs, ``data:``
        URIs and ``#anchors`` are left as they are.
    heading_level : int, default 3
        The level given to the fragment's highest headings; the others keep their depth
        below it (capped at ``<h6>``).

    Returns
    -------
    str
        The HTML fragment. Columns of a table whose header contains "thesis" (any case)
        have ``class="thesis"`` on their header and body cells.

    Examples
    --------
    >>> print(markdown_to_html("| x | thesis |\\n|---|---|\\n| 1 | 2 |"), end="")
    <table>
    <thead>
    <tr>
    <th>x</th>
    <th class="thesis">thesis</th>
    </tr>
    </thead>
    <tbody>
    <tr>
    <td>1</td>
    <td class="thesis">2</td>
    </tr>
    </tbody>
    </table>
    """
    md = _renderer()
    tokens = md.parse(text)
    _rebase(tokens, base)
    _shift_headings(tokens, heading_level)
    _mark_thesis_columns(tokens)
    return md.renderer.render(tokens, md.options, {})


def render_index(
    result: ReproduceResult, *, versions: Mapping[str, Any], finished: str | None
) -> str:
    """The whole ``index.html`` of a run, as a string.

    Parameters
    ----------
    result : ReproduceResult
        The run so far: chapters pending, running, ok or failed.
    versions : mapping
        ``cinav_version``, ``python_version``, ``numpy_version``, ``platform`` and
        ``packages`` (distribution name → version).
    finished : str or None
        End of the run (UTC, ISO 8601), or ``None`` while it is still going.

    Returns
    -------
    str
        A complete, self-contained HTML5 document. Every piece of chapter text is escaped.
    """
    failed = result.failed
    state = f"finished {finished}" if finished else "in progress (not complete)"
    rows = [
        ("cinav", versions.get("cinav_version", "?")),
        ("Python", versions.get("python_version", "?")),
        ("numpy", versions.get("numpy_version", "?")),
        ("platform", versions.get("platform", "?")),
        (
            "packages",
            ", ".join(f"{k} {v}" for k, v in dict(versions.get("packages") or {}).items()) or "—",
        ),
        ("seed", str(result.seed)),
        ("quick", "yes" if result.quick else "no"),
        ("data", "none" if result.data_dir is None else str(result.data_dir)),
        ("jobs", str(result.jobs)),
        ("started", result.timestamp),
        ("state", state),
        ("complete", "yes" if finished else "no"),
        ("failed chapters", ", ".join(failed) if failed else "none"),
    ]
    run_html = "\n".join(f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in rows)
    toc = "\n".join(
        f'<li><a href="#{_anchor(run.name)}">{escape(run.title)}</a> '
        f"{_status_badge(run.status)}</li>"
        for run in result.chapters.values()
    )
    sections = "\n".join(_chapter_section(run) for run in result.chapters.values())
    banner = "" if finished else '<p class="incomplete">This run has not finished.</p>\n'
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>cinav reproduce (seed {result.seed}{', quick' if result.quick else ''})</title>\n"
        f"<style>{_CSS}</style>\n</head>\n<body>\n"
        "<header>\n<h1>cinav reproduce</h1>\n"
        f'{banner}<dl class="run">\n{run_html}\n</dl>\n</header>\n'
        f'<nav>\n<h2 id="contents">Contents</h2>\n<ol class="toc">\n{toc}\n</ol>\n</nav>\n'
        f"<main>\n{sections}\n</main>\n</body>\n</html>\n"
    )


def _anchor(name: str) -> str:
    return "chapter-" + quote(name, safe="")


def _status_badge(status: str) -> str:
    return f'<span class="status status-{escape(status)}">{escape(status)}</span>'


def _chapter_section(run: ChapterRun) -> str:
    seconds = "" if run.elapsed_s is None else f" in {run.elapsed_s:.1f} s"
    parts = [
        f'<section class="chapter" id="{_anchor(run.name)}">',
        f"<h2>{escape(run.title)}</h2>",
        f'<p class="meta">chapter <code>{escape(run.name)}</code>: '
        f"{_status_badge(run.status)}{escape(seconds)}</p>",
    ]
    if run.status == "failed":
        parts.append(f'<pre class="error">{escape(run.error or "failed")}</pre>')
        if run.traceback:
            parts.append(
                f"<details><summary>traceback</summary><pre>{escape(run.traceback)}</pre></details>"
            )
    chapter = run.result
    if chapter is not None:
        if chapter.data_note:
            parts.append(
                f'<p class="data-note"><strong>Data differ from the thesis:</strong> '
                f"{escape(chapter.data_note)}</p>"
            )
        body, subtitle = _split_heading(chapter.summary_md)
        if subtitle and subtitle.strip() != run.title.strip():
            parts.append(f'<p class="subtitle">{escape(subtitle)}</p>')
        parts.append(markdown_to_html(body, base=quote(run.name, safe="")))
        if chapter.config:
            parts.append(
                f"<details><summary>config</summary><pre>{escape(_config_text(chapter.config))}"
                "</pre></details>"
            )
    parts.append("</section>")
    return "\n".join(parts)


def _split_heading(text: str) -> tuple[str, str]:
    """Split off the chapter's own title: a leading heading above all the others.

    The section already names the chapter, so such a heading is shown as a subtitle only;
    a leading heading at the level of later ones opens a sub-section and stays.
    """
    stripped = text.lstrip()
    match = re.match(r"(#{1,6})[ \t]+([^\n]*)\n?", stripped)
    if match is None:
        return text, ""
    rest = stripped[match.end() :]
    later = [len(m.group(1)) for m in re.finditer(r"^ {0,3}(#{1,6})[ \t]", rest, flags=re.M)]
    if later and min(later) <= len(match.group(1)):
        return text, ""
    return rest, re.sub(r"[ \t]+#+[ \t]*$", "", match.group(2)).strip()


def _config_text(config: Mapping[str, Any]) -> str:
    return json.dumps(to_jsonable(dict(config)), indent=2, sort_keys=True, default=repr)


def _is_relative(url: str) -> bool:
    return bool(url) and not url.startswith(("/", "#", "\\")) and not _SCHEME.match(url)


def _rebase(tokens: list[Token], base: str) -> None:
    if not base:
        return
    for token in _walk(tokens):
        for attr in ("src", "href"):
            value = token.attrGet(attr)
            if isinstance(value, str) and _is_relative(value):
                token.attrSet(attr, f"{base}/{value}")


def _shift_headings(tokens: list[Token], level: int) -> None:
    levels = [int(t.tag[1]) for t in tokens if t.type == "heading_open"]
    if not levels:
        return
    shift = level - min(levels)
    for token in tokens:
        if token.type in ("heading_open", "heading_close"):
            token.tag = f"h{max(1, min(6, int(token.tag[1]) + shift))}"


def _mark_thesis_columns(tokens: list[Token]) -> None:
    thesis: set[int] = set()
    column = 0
    for k, token in enumerate(tokens):
        if token.type == "table_open":
            thesis = set()
        elif token.type == "tr_open":
            column = 0
        elif token.type in ("th_open", "td_open"):
            if token.type == "th_open":
                content = tokens[k + 1].content if k + 1 < len(tokens) else ""
                if "thesis" in content.lower():
                    thesis.add(column)
            if column in thesis:
                token.attrJoin("class", "thesis")
            column += 1


def _walk(tokens: list[Token]) -> Iterator[Token]:
    for token in tokens:
        yield token
        if token.children:
            yield from _walk(token.children)
