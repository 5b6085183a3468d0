"""index.html in a real browser: headless Chromium through chromedriver (selenium).

Skipped, with the reason, when selenium, chromium or chromedriver is missing (``.ci/run``
installs Debian's ``chromium`` and ``chromium-driver`` where it can). The driver is given
explicitly, so Selenium Manager never tries to download a browser or a driver.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cinav.report import ChapterResult, run_reproduce

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _why_not() -> str | None:
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (cinav[test])"
    if _browser() is None:
        return "no chromium on PATH (Debian: apt-get install chromium)"
    if shutil.which("chromedriver") is None:
        return "no chromedriver on PATH (Debian: apt-get install chromium-driver)"
    return None


_WHY = _why_not()
needs_browser = pytest.mark.skipif(_WHY is not None, reason=_WHY or "")


@pytest.fixture
def driver(tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,900",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
    ):
        options.add_argument(arg)
    options.binary_location = _browser()
    service = Service(executable_path=shutil.which("chromedriver"))
    drv = webdriver.Chrome(service=service, options=options)
    drv.set_page_load_timeout(60)
    try:
        yield drv
    finally:
        drv.quit()


def _png(kind: str) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 1.5), dpi=50)
    ax.plot([0, 1, 2], [0, 1, 0] if kind == "walk" else [1, 0, 1])
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def _md_tables(markdown: str) -> int:
    """Number of Markdown tables: header rows followed by a delimiter row (``|---|:--:|``).

    Every one must become a ``<table>`` on the page; one whose header has more cells than its
    delimiter (an unescaped ``|`` inside a cell) would stay a paragraph, and the count fails.
    """
    lines = markdown.splitlines()
    delimiter = re.compile(r"^\|(?:\s*:?-+:?\s*\|)+\s*$")
    return sum(
        1 for k in range(1, len(lines)) if delimiter.match(lines[k]) and lines[k - 1].strip()
    )


def _check_page(driver, index: Path, *, min_tables: int, shot: Path) -> list[str]:
    """Load ``index`` from disk; every image decoded, tables there, screenshot saved."""
    driver.get(index.resolve().as_uri())
    driver.execute_script(
        "return Promise.all(Array.from(document.images).map(i => i.decode().catch(() => null)));"
    )
    images = driver.execute_script(
        "return Array.from(document.images).map(i => "
        "({src: i.getAttribute('src'), complete: i.complete, width: i.naturalWidth}));"
    )
    broken = [im for im in images if not (im["complete"] and im["width"] > 0)]
    assert broken == [], f"images that did not load: {broken}"
    n_tables = driver.execute_script("return document.querySelectorAll('table').length;")
    assert n_tables >= min_tables
    assert driver.execute_script("return document.querySelectorAll('section.chapter').length;")
    assert driver.save_screenshot(str(shot))
    data = shot.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG_MAGIC)
    return [im["src"] for im in images]


@needs_browser
def test_fake_report_with_figures_renders_in_chromium(tmp_path, driver):
    table = "| method | ours | thesis |\n|---|---:|---:|\n| es | 0.2 | 0.3 |"
    summary = f"### One\n\n{table}\n\n![walk.png](walk.png)\n\n### Two\n\n{table}\n\n"
    summary += "![map.png](map.png)"

    def chapter(*, seed, quick):
        return ChapterResult(
            "figs",
            "Figures",
            {"x": 1},
            summary,
            config={"seed": seed},
            figures={"walk.png": _png("walk"), "map.png": _png("map")},
            data_note="generated figures",
        )

    def broken(*, seed, quick):
        raise RuntimeError("the solver diverged")

    out = tmp_path / "out"
    run_reproduce(out, quick=True, chapters={"figs": chapter, "broken": broken})
    srcs = _check_page(
        driver, out / "index.html", min_tables=_md_tables(summary), shot=tmp_path / "a.png"
    )
    assert srcs == ["figs/walk.png", "figs/map.png"]
    thesis = driver.execute_script("return document.querySelectorAll('th.thesis').length;")
    assert thesis == 2
    assert "the solver diverged" in driver.find_element("id", "chapter-broken").text


@needs_browser
def test_real_quick_report_renders_in_chromium(tmp_path, driver):
    """``cinav reproduce --quick`` for the lattice chapter (tables) and the hose chapter (its
    figure-4.5 strip, a real PNG): every table drawn, every image decoded."""
    out = tmp_path / "real"
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "cinav", "reproduce", "--quick", "--only", "lattice,hose",
         "--out", str(out)],
        capture_output=True, text=True, timeout=300, env=env,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert str(out / "index.html") in proc.stdout.replace("\n", "")
    summary = "\n".join((out / c / "summary.md").read_text() for c in ("lattice", "hose"))
    srcs = _check_page(
        driver, out / "index.html", min_tables=_md_tables(summary), shot=tmp_path / "b.png"
    )
    assert "hose/figure_4_5.png" in srcs
    for src in srcs:
        assert (out / src).is_file()
    assert driver.find_element("id", "chapter-lattice").text
    assert driver.find_element("id", "chapter-hose").text
