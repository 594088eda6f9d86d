"""Debian's Chromium driven by Playwright for the viewer tests (no browser download: the
system /usr/bin/chromium through ``executable_path``; software WebGL through SwiftShader)."""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]


def chromium_path() -> str | None:
    for p in (os.environ.get("HEADFORGE_CHROMIUM"), shutil.which("chromium"), "/usr/bin/chromium"):
        if p and os.path.isfile(p) and os.access(p, os.X_OK):
            return p
    return None


def launch(playwright):
    """A headless Chromium, or pytest.skip saying what is missing."""
    exe = chromium_path()
    if exe is None:
        pytest.skip("no Chromium (apt-get install chromium; `make setup` installs it)")
    return playwright.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS)


def sync_playwright():
    """playwright.sync_api.sync_playwright, or pytest.skip when the package is absent."""
    api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (a dev dependency)")
    return api.sync_playwright()


def open_page(browser, url: str, *, width: int = 1000, height: int = 640):
    """(page, console errors list): ``url`` loaded and the viewer ready."""
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("window.headforge && window.headforge.firstFrameMs !== null", timeout=120_000)
    page.evaluate("window.headforge.ready")
    return page, errors
