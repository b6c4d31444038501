"""The documentation site and ``report.html`` in a real browser (headless Chromium).

What a reader sees, checked in Debian's ``chromium`` driven by Playwright (the system browser,
no download): the built site, served on localhost, and the report of
``edgeagree reproduce --quick``, opened as a file. On every page: no console error, no failed
or external request (the site and the report work offline), every image loaded. On the API,
theory, errata, conventions pages: no raw Sphinx role and no raw LaTeX in the text, and math
elements (MathML) present.

The site is built by the test (``mkdocs build --strict``) unless ``EDGEAGREE_SITE`` names a
built one (``.ci/run`` passes the one it built). Screenshots are written only on request:
``EDGEAGREE_SCREENSHOTS=/tmp/shots pytest tests/test_browser.py -n 0`` (never
committed). Skipped, with the reason, where no Chromium or Playwright is installed; CI
installs both.
"""

from __future__ import annotations

import functools
import http.server
import os
import re
import shutil
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = next(
    (p for p in (shutil.which("chromium"), shutil.which("chromium-browser")) if p), None
)
if CHROMIUM is None:
    pytest.skip("no chromium on PATH (apt-get install chromium)", allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api", reason="pip install playwright")

#: slow only when the site must be built here (minutes); .ci/run builds it first and passes it
#: in EDGEAGREE_SITE, and then these tests are a page load each
pytestmark = [] if os.environ.get("EDGEAGREE_SITE") else [pytest.mark.slow]
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
]  # fmt: skip
ROLE = re.compile(r":(?:func|class|meth|mod|attr|data|obj|exc):`?")
LATEX = re.compile(r"\$|\\(?:frac|sqrt|lambda|sigma|delta|alpha|beta|xi|hat|odot|sum|le|ge)\b")
#: Pages whose text is checked for raw roles and LaTeX, and that must show math.
MATH_PAGES = ["theory/", "errata/", "conventions/", "edge-space/", "api/simulation/",
              "api/graph/", "api/metrics/", "tutorials/notebook/"]  # fmt: skip
API_PAGES = sorted(
    f"api/{p.stem}/" for p in (ROOT / "docs" / "api").glob("*.md") if p.stem != "index"
)
OTHER_PAGES = ["", "reproduction/", "tutorials/own-graph/", "tutorials/own-model/",
               "tutorials/choose-sigma/", "tutorials/sweep/", "tutorials/xarray/"]  # fmt: skip
# the text a reader sees, without code (it may show source) and math (rendered)
TEXT_JS = """() => {
  const root = document.querySelector('article') || document.body;
  const copy = root.cloneNode(true);
  copy.querySelectorAll('code, pre, math, script, style').forEach(e => e.remove());
  return copy.innerText;
}"""
IMAGES_JS = """async () => {
  const imgs = [...document.images];
  await Promise.all(imgs.map(i => i.complete ? null : new Promise(r => {
    i.onload = r; i.onerror = r; })));
  return imgs.map(i => [i.getAttribute('src').slice(0, 80), i.naturalWidth]);
}"""


MATH_HEIGHT_JS = """() => Math.max(0, ...[...document.querySelectorAll('math')]
  .map(m => m.getBoundingClientRect().height))"""


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("EDGEAGREE_SITE")
    if given:
        return Path(given)
    for tool in ("mkdocs", "mkdocstrings", "material", "nbconvert"):
        pytest.importorskip(tool, reason="building the site needs the docs extra")
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "PYTHONPATH": str(ROOT / "src")}
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, timeout=900)
    return out


@pytest.fixture(scope="module")
def server(site: Path) -> Iterator[str]:
    handler = functools.partial(QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:
        pass


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("repro") / "quick"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "edgeagree.cli", "reproduce", "--quick", "--out", str(out)]
    subprocess.run(cmd, env=env, check=True, timeout=900, capture_output=True)
    return out / "report.html"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


def _visit(browser: Any, url: str, allowed: str) -> dict[str, Any]:
    """Open ``url``; return its console errors, failed or outside requests, images, text."""
    page = browser.new_page()
    problems: list[str] = []
    page.on(
        "console", lambda m: problems.append(f"console: {m.text}") if m.type == "error" else None
    )
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))

    def route(r: Any) -> None:
        if r.request.url.startswith(allowed) or r.request.url.startswith("data:"):
            r.continue_()
        else:
            problems.append(f"outside request: {r.request.url}")
            r.abort()

    page.route("**/*", route)
    page.goto(url, wait_until="load")
    page.wait_for_load_state("networkidle")
    info = {
        "problems": problems,
        "images": page.evaluate(IMAGES_JS),
        "text": page.evaluate(TEXT_JS),
        "math": page.evaluate("document.querySelectorAll('math').length"),
        "math_height": page.evaluate(MATH_HEIGHT_JS),
    }
    shots = os.environ.get("EDGEAGREE_SCREENSHOTS")
    if shots:
        name = re.sub(r"[^A-Za-z0-9]+", "_", url.split("//", 1)[1]).strip("_") or "index"
        Path(shots).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(shots) / f"{name}.png"), full_page=True)
    page.close()
    return info


@pytest.mark.parametrize("path", sorted({*API_PAGES, *MATH_PAGES, *OTHER_PAGES}))
def test_site_page_in_chromium(browser: Any, server: str, path: str) -> None:
    info = _visit(browser, server + path, allowed=server)
    assert not info["problems"], info["problems"]
    broken = [src for src, width in info["images"] if width == 0]
    assert not broken, f"images not loaded: {broken}"
    if path.startswith("api/") or path in MATH_PAGES:
        assert not ROLE.findall(info["text"]), ROLE.findall(info["text"])[:5]
        raw = [
            info["text"][max(0, m.start() - 30) : m.end() + 30]
            for m in LATEX.finditer(info["text"])
        ]
        assert not raw, f"raw LaTeX: {raw[:5]}"
    if path in MATH_PAGES:
        assert info["math"] > 0 and info["math_height"] > 5  # MathML laid out by the browser


def test_tutorials_and_reproduction_show_figures(browser: Any, server: str) -> None:
    for path in ["reproduction/", *(p for p in OTHER_PAGES if p.startswith("tutorials/"))]:
        images = _visit(browser, server + path, allowed=server)["images"]
        assert any("figures/" in src and width > 100 for src, width in images), path


def test_report_html_in_chromium(browser: Any, report: Path) -> None:
    info = _visit(browser, report.as_uri(), allowed=report.as_uri())
    assert not info["problems"], info["problems"]
    assert len(info["images"]) >= 5 and all(width > 100 for _, width in info["images"])
    assert all(src.startswith("data:image/png;base64,") for src, _ in info["images"])
    assert info["math"] >= 5 and info["math_height"] > 5
    raw = [
        info["text"][max(0, m.start() - 30) : m.end() + 30] for m in LATEX.finditer(info["text"])
    ]
    assert not raw, f"raw LaTeX: {raw[:5]}"
    assert "https://edgeagree.readthedocs.io/errata/" in info["text"]
    assert "docs/errata.md" not in info["text"]
