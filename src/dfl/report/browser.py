"""Open a ``report.html`` in a real headless Chromium and record what a reader would see.

Used by the test suite (``tests/report/test_html_browser.py``) and by
``tools/screenshot_report.py`` (the README's screenshot). Needs the ``playwright``
Python package (the ``test`` extra) and a Chromium on the machine -- the system's
(Debian's ``chromium`` package, ``/usr/bin/chromium``), never a downloaded one.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["CHROMIUM_ARGS", "find_chromium", "PageCheck", "check_page"]

#: Command-line flags for a headless Chromium that stays offline and quiet.
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync")

_CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """Path of a system Chromium: ``$DFL_CHROMIUM``, then ``chromium`` (and its other names) on the PATH."""
    env = os.environ.get("DFL_CHROMIUM")
    if env:
        return env if Path(env).is_file() else None
    for name in _CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageCheck:
    """What the browser saw on the page.

    Attributes
    ----------
    console_errors : list of str
        Console messages of type ``error`` and uncaught page errors.
    failed_requests : list of str
        Requests that failed, and any request that left the page's own file
        (``http(s)``: the page must work offline).
    images : list of dict
        ``{"id", "naturalWidth", "naturalHeight", "complete", "inFigure"}`` of every ``<img>`` (``inFigure``:
        inside a ``<figure>``, not a thumbnail).
    svgs : list of dict
        ``{"id", "width", "height"}`` (bounding box, CSS px) of every figure's inline ``<svg>``.
    figures : int
        Number of ``<figure>`` elements.
    claim_verdicts : list of str
        The verdict of each row of the claims table, in order.
    claim_verdicts_long : list of str
        The long-horizon verdict of each row (empty when the table has no such column).
    screenshot : bytes
        Full-page PNG at the requested width.
    page_height : int
        Height of the page, CSS px.
    canvases : list of dict
        ``{"id", "width", "height", "inked"}`` of every ``<canvas>``: bounding box (CSS px) and the
        number of pixels drawn (not transparent).
    actions : dict
        What the ``actions`` callable of :func:`check_page` returned.
    """

    console_errors: list = field(default_factory=list)
    failed_requests: list = field(default_factory=list)
    images: list = field(default_factory=list)
    svgs: list = field(default_factory=list)
    figures: int = 0
    claim_verdicts: list = field(default_factory=list)
    claim_verdicts_long: list = field(default_factory=list)
    screenshot: bytes = b""
    page_height: int = 0
    canvases: list = field(default_factory=list)
    actions: dict = field(default_factory=dict)


_PROBE = """() => {
  const imgs = Array.from(document.querySelectorAll('img')).map(i => ({
      id: (i.closest('figure') || i).id || i.alt, naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight,
      complete: i.complete, inFigure: i.closest('figure') !== null}));
  const svgs = Array.from(document.querySelectorAll('figure svg')).map(s => {
      const r = s.getBoundingClientRect(); return {id: s.closest('figure').id, width: r.width, height: r.height}; });
  const rows = Array.from(document.querySelectorAll('#claims-table tbody tr'));
  const canvases = Array.from(document.querySelectorAll('canvas')).map((c, k) => {
      const r = c.getBoundingClientRect(), px = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let inked = 0; for (let i = 3; i < px.length; i += 4) if (px[i] > 0) inked++;
      return {id: c.id || ('canvas' + k), width: r.width, height: r.height, inked: inked}; });
  return {images: imgs, svgs: svgs, canvases: canvases, figures: document.querySelectorAll('figure').length,
          verdicts: rows.map(r => { const v = r.querySelector('[data-verdict]');
                                    return v ? v.dataset.verdict : null; }),
          verdictsLong: rows.map(r => { const v = r.querySelector('[data-verdict-long]');
                                        return v ? v.dataset.verdictLong : null; }).filter(v => v !== null),
          height: document.documentElement.scrollHeight};
}"""


def check_page(html_path, *, width: int = 1280, height: int = 800, executable: str | None = None,
               timeout_s: float = 60.0, full_page: bool = True, actions=None) -> PageCheck:
    """Load ``html_path`` from disk in headless Chromium and collect a :class:`PageCheck`.

    Parameters
    ----------
    html_path : str or Path
        The page (opened as a ``file://`` URL).
    width, height : int
        Viewport, CSS px.
    executable : str, optional
        Chromium binary (default :func:`find_chromium`).
    timeout_s : float
        Limit for loading the page, and again for its images to complete, s (playwright's
        ``TimeoutError`` beyond it).
    full_page : bool
        Screenshot the whole page (True) or the first viewport (``width`` x ``height``).
    actions : callable(page) -> dict, optional
        Run on the loaded page (a playwright ``Page``) after the probe and the screenshot,
        e.g. to drive the zoomable chart; its result is :attr:`PageCheck.actions`. Console
        errors it causes are collected too.

    Returns
    -------
    PageCheck

    Raises
    ------
    RuntimeError
        If playwright is not installed or no Chromium is found.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise RuntimeError("the playwright Python package is needed (pip install -e '.[test]')") from exc
    executable = executable or find_chromium()
    if executable is None:
        raise RuntimeError("no Chromium found (install Debian's chromium package, or set DFL_CHROMIUM)")
    url = Path(html_path).resolve().as_uri()
    timeout_ms = timeout_s * 1e3   # playwright's unit, for the load and for the images
    result = PageCheck()
    profile = tempfile.mkdtemp(prefix="dfl-chromium-")
    try:
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                profile, executable_path=executable, headless=True, args=list(CHROMIUM_ARGS),
                viewport={"width": int(width), "height": int(height)}, offline=True)
            try:
                page = context.new_page()
                page.on("console", lambda m: result.console_errors.append(m.text) if m.type == "error" else None)
                page.on("pageerror", lambda e: result.console_errors.append(f"uncaught: {e}"))
                page.on("requestfailed", lambda r: result.failed_requests.append(
                    f"{r.url[:120]}: {r.failure}"))

                def outside(request):
                    if not request.url.startswith(("file:", "data:", "about:")):
                        result.failed_requests.append(f"{request.url[:120]}: leaves the page (not offline)")

                page.on("request", outside)
                page.goto(url, wait_until="load", timeout=timeout_ms)
                page.wait_for_function("() => Array.from(document.images).every(i => i.complete)",
                                       timeout=timeout_ms)
                probe = page.evaluate(_PROBE)
                result.images = probe["images"]
                result.svgs = probe["svgs"]
                result.figures = int(probe["figures"])
                result.claim_verdicts = list(probe["verdicts"])
                result.claim_verdicts_long = list(probe["verdictsLong"])
                result.page_height = int(probe["height"])
                result.canvases = list(probe["canvases"])
                result.screenshot = page.screenshot(full_page=full_page, type="png")
                if actions is not None:
                    result.actions = dict(actions(page) or {})
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return result
