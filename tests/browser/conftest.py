"""Fixtures for the real-browser tests: one JupyterLab server and one chromium per test module and
pytest worker (free port each, so ``pytest -n 2`` never clashes), a fresh page per test.

Without chromium the browser tests are skipped with a message saying how to install it; under
``CI=true`` a missing browser is a failure instead.
"""

from __future__ import annotations

import pytest

from navlab_lab_driver import REPO, browser_missing_reason, copy_notebooks, in_ci, new_page, start_lab


@pytest.fixture(scope="module")
def chromium_browser():
    """Debian's chromium driven by Playwright (never a downloaded browser build)."""
    reason = browser_missing_reason()
    if reason:
        if in_ci():
            pytest.fail(f"CI=true and the browser tests cannot run: {reason}", pytrace=False)
        pytest.skip(f"browser tests skipped: {reason}")
    from navlab_lab_driver import launch_chromium

    with launch_chromium() as browser:
        yield browser


@pytest.fixture(scope="module")
def lab_server(tmp_path_factory, chromium_browser):
    """JupyterLab serving a temporary copy of ``notebooks/`` (outputs never reach the committed files)."""
    root = tmp_path_factory.mktemp("lab-root")
    copy_notebooks(REPO / "notebooks", root)
    server = start_lab(root, tmp_path_factory.mktemp("lab-home"))
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def lab_page(chromium_browser):
    page = new_page(chromium_browser)
    try:
        yield page
    finally:
        page.context.close()
