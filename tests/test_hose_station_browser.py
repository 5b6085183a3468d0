"""The station's page in a real browser: headless Chromium through chromedriver (selenium).

Issue 16's checks on ``--sim``: frames arrive (the image changes), the threshold slider changes
the controller's thresholds on the server, pause stops the simulated time, a bad value shows an
error and leaves the old value. Skipped, with the reason, when selenium, chromium or
chromedriver is missing (as ``tests/test_report_browser.py``); the driver is given explicitly,
so Selenium Manager never downloads anything.
"""

from __future__ import annotations

import shutil
import socket
import threading
import time

import pytest

pytest.importorskip("fastapi", reason="the station's web stack (pip install 'cinav[station]')")
pytest.importorskip("uvicorn", reason="the station's server (pip install 'cinav[station]')")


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
pytestmark = pytest.mark.skipif(_WHY is not None, reason=_WHY or "")


def _until(predicate, timeout=20.0, every=0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"not within {timeout} s: {predicate}")


@pytest.fixture
def served(tmp_path):
    import uvicorn

    from cinav.hose.loop import EpisodeConfig, HoseLoop
    from cinav.hose.station import Station
    from cinav.hose.station.app import create_app

    st = Station(HoseLoop(EpisodeConfig(settle_s=0.0), 2), mode="sim", out_dir=tmp_path)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = uvicorn.Server(
        uvicorn.Config(create_app(st), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    _until(lambda: server.started)
    try:
        yield st, f"http://127.0.0.1:{port}/"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@pytest.fixture
def driver(tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in (
        "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--window-size=1400,1000",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
    ):  # fmt: skip
        options.add_argument(arg)
    options.binary_location = _browser()
    drv = webdriver.Chrome(
        service=Service(executable_path=shutil.which("chromedriver")), options=options
    )
    drv.set_page_load_timeout(60)
    try:
        yield drv
    finally:
        drv.quit()


def test_page_drives_the_simulated_station(served, driver):
    from selenium.webdriver.common.by import By

    st, url = served
    driver.get(url)
    text = lambda i: driver.find_element(By.ID, i).text  # noqa: E731
    src = lambda: driver.execute_script("return img.src")  # noqa: E731
    _until(lambda: text("frame") not in ("", "-"))  # the first frame came over the WebSocket

    # frames arrive: start, and the image changes
    driver.find_element(By.ID, "start").click()
    first = _until(lambda: src() or None)
    _until(lambda: st.loop.frame >= 5 and src() != first)
    assert int(text("frame")) >= 1 and st.running

    # the threshold slider changes the controller's thresholds on the server
    driver.execute_script(
        "const e = document.getElementById('stretched_max'); e.value = 0.2;"
        "e.dispatchEvent(new Event('input'));"
    )
    _until(lambda: st.loop.config.control.stretched_max == pytest.approx(0.2))
    assert st.loop.controller.params.stretched_max == pytest.approx(0.2)

    # pause stops the simulated time
    driver.find_element(By.ID, "pause").click()
    _until(lambda: not st.running)
    time.sleep(0.3)  # a step under way ends
    t_paused = st.loop.t
    time.sleep(0.6)  # six camera periods
    assert st.loop.t == t_paused
    _until(lambda: text("reply").startswith("paused"))  # the server's reply, shown

    # a bad value shows an error and leaves the old value in force
    copies = st.loop.config.radio_copies
    box = driver.find_element(By.ID, "radio_copies")
    box.clear()
    box.send_keys("-2")
    driver.find_element(By.ID, "apply").click()
    message = _until(lambda: text("error"))
    assert "radio_copies" in message
    assert st.loop.config.radio_copies == copies
