"""Load a report page in real headless Chromium (Debian's chromium + chromium-driver, driven by Selenium).

Why Selenium and chromedriver: they are Debian's packaged pair (``tools/ensure-chromium``
installs them), Selenium's WebDriver API gives the page's DOM and the browser's console log
directly (``goog:loggingPrefs``), and nothing is downloaded at run time (the driver's path is
given, so Selenium Manager is not consulted). Playwright would want its own browser build,
which a closed network cannot fetch.

Without Chromium the browser tests skip with the reason, except under CI (``CI`` set), where
they fail: CI must not pass by skipping them.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

# the flags that work on a closed network: no sandbox (root in CI), no GPU, no background fetches
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage", "--window-size=1280,900")

# what the page reports about itself once loaded: every image, the contents' links and whether their targets exist,
# the resources fetched (a self-contained page fetches none: data URIs are not fetches), text length
INSPECT = """
const imgs = [...document.images].map(i => ({complete: i.complete, width: i.naturalWidth, height: i.naturalHeight,
                                             src: i.getAttribute('src').slice(0, 22), alt: i.alt}));
const toc = [...document.querySelectorAll('nav.toc a')].map(a => a.getAttribute('href'));
const missing = toc.filter(h => !h.startsWith('#') || document.getElementById(decodeURIComponent(h.slice(1))) === null);
const inner = [...document.querySelectorAll('a[href^="#"]')].map(a => a.getAttribute('href'));
const inner_missing = inner.filter(h => document.getElementById(decodeURIComponent(h.slice(1))) === null);
const fetched = performance.getEntriesByType('resource').map(r => r.name).filter(n => !n.startsWith('data:'));
return {images: imgs, toc: toc, missing_targets: missing, links: inner.length - toc.length, missing_link_targets: inner_missing,
        fetched: fetched, scripts: document.scripts.length,
        text: document.body.innerText, ready: document.readyState, pwned: window.pwned === undefined ? null : window.pwned};
"""


def _executables():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return chromium, driver


def require_chromium():
    """(chromium, chromedriver) paths; skip (fail under CI) with the reason when they or Selenium are missing."""
    chromium, driver = _executables()
    reason = None
    if chromium is None or driver is None:
        reason = ("Chromium is not installed (need chromium and chromedriver: "
                  "`tools/ensure-chromium`, i.e. apt-get install chromium chromium-driver)")
    else:
        try:
            import selenium  # noqa: F401
        except ImportError:
            reason = "Selenium is not installed (pip install -e '.[test]')"
    if reason:
        if os.environ.get("CI"):
            pytest.fail(f"CI is set and the report's browser test cannot run: {reason}")
        pytest.skip(reason)
    return chromium, driver


def inspect(page: Path, screenshot: Path | None = None) -> dict:
    """Open ``page`` (a file) in headless Chromium; return what :data:`INSPECT` finds plus the browser's log."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, driver_path = require_chromium()
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for f in FLAGS:
        opts.add_argument(f)
    profile = tempfile.mkdtemp(prefix="tvadapt-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_path), options=opts)
    try:
        driver.set_page_load_timeout(60)
        driver.get(Path(page).resolve().as_uri())  # normally returns once the load event has fired
        # but on a loaded machine it was seen to return at readyState "interactive" (a 4.6 MB page of data
        # URIs still decoding): wait for "complete" explicitly, up to the same 60 s, before inspecting
        from selenium.webdriver.support.ui import WebDriverWait
        WebDriverWait(driver, 60, poll_frequency=0.1).until(lambda d: d.execute_script("return document.readyState") == "complete")
        found = driver.execute_script(INSPECT)
        found["log"] = driver.get_log("browser")
        if screenshot is not None:
            driver.save_screenshot(str(screenshot))
        return found
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
