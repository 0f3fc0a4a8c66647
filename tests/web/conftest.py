"""Fixtures of the GUI tests: one real server running the simulator, Debian's headless chromium, pages."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT))

from bench.gui_harness import CHROMIUM_PATH, GuiServer, launch_chromium  # noqa: E402

ARTIFACTS = REPO_ROOT / "artifacts" / "web"
EXPECT_TIMEOUT_MS = 15_000  # Playwright's expect() retries its assertion this long (5 s by default)


def _require_browser_deps() -> None:
    if not Path(CHROMIUM_PATH).exists():
        pytest.fail(f"{CHROMIUM_PATH} is missing: `make test` installs Debian's chromium", pytrace=False)
    if not (REPO_ROOT / "web" / "vendor" / "uPlot.esm.js").exists():
        pytest.fail("web/vendor/ is missing: run `npm ci` (or `make test`)", pytrace=False)


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    with GuiServer(tmp_path_factory.mktemp("gui-server")) as srv:
        srv.start_sim()
        yield srv


@pytest.fixture(scope="session")
def browser():
    _require_browser_deps()
    from playwright.sync_api import expect, sync_playwright

    expect.set_options(timeout=EXPECT_TIMEOUT_MS)
    with sync_playwright() as pw:
        browser = launch_chromium(pw)
        yield browser
        browser.close()


class Page:
    """A browser page on the GUI that records console errors and uncaught exceptions."""

    def __init__(self, browser, server, token: str | None, init_script: str = ""):
        self.context = browser.new_context(viewport={"width": 1600, "height": 1000}, accept_downloads=True)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))
        self.failed_requests: list[str] = []
        self.page.on("requestfailed", lambda r: self.failed_requests.append(f"{r.url}: {r.failure}"))
        if token is not None:
            self.page.add_init_script(
                f"localStorage.setItem('airship-gs.token', {token!r});"
                "localStorage.setItem('airship-gs.token-asked', '1');")
        if init_script:
            self.page.add_init_script(init_script)
        self.page.goto(server.url + "/")
        self.wait_until_wired()

    def wait_until_wired(self) -> None:
        """Wait for main.js to have wired the page (its last statement), or say why it did not."""
        from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

        try:
            self.page.wait_for_function("window.airshipGs !== undefined", timeout=15_000)
        except PlaywrightTimeoutError:
            raise AssertionError(f"the GUI's scripts did not finish loading: errors {self.errors}, "
                                 f"failed requests {self.failed_requests}") from None

    def tab(self, name: str) -> None:
        self.page.click(f"#tabs button[data-tab={name}]")

    def screenshot(self, name: str) -> Path:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        path = ARTIFACTS / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path


@pytest.fixture
def operator(browser, server):
    """A page that has the operator token."""
    page = Page(browser, server, server.token)
    yield page
    page.context.close()


@pytest.fixture
def viewer(browser, server):
    """A page of a first visit without a token."""
    page = Page(browser, server, None)
    yield page
    page.context.close()
