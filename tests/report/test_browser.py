"""dfl.report.browser on a small hand-written page: where Chromium is found, and each field of what the
headless browser reports (console errors, requests leaving the page, images, SVGs, canvases, the claims
table's verdicts, the page height and the screenshot), every value known from the page's source."""

import io
import os

import pytest

from dfl.report import browser

# a 3x2 PNG, an SVG 200x100 px in a figure, a 50x40 canvas with a 10x4 px rectangle drawn, a thumbnail outside
# any figure, two claim rows (one without a long verdict), one console error, one uncaught exception, one request
# to the net
_PNG = ("iVBORw0KGgoAAAANSUhEUgAAAAMAAAACCAIAAAASFvFNAAAAEUlEQVR4nGP4z8DAwMDAAIQAIQoB/0x0PmsAAAAASUVORK5CYII=")
PAGE = f"""<!doctype html><html><head><meta charset="utf-8"><title>t</title></head><body style="margin:0">
<figure id="figA"><img src="data:image/png;base64,{_PNG}" alt="a"></figure>
<figure id="figB"><svg width="200" height="100"><rect width="10" height="10"/></svg></figure>
<img id="thumb" alt="thumb" src="data:image/png;base64,{_PNG}">
<canvas id="cv" width="50" height="40" style="width:50px;height:40px"></canvas>
<table id="claims-table"><tbody>
<tr><td><span data-verdict="agrees" data-verdict-long="holds">agrees</span></td></tr>
<tr><td><span data-verdict="does not hold">no</span></td></tr>
</tbody></table>
<div style="height:1500px"></div>
<img alt="remote" src="http://192.0.2.1/x.png" onerror="this.remove()">
<script>
const c = document.getElementById('cv').getContext('2d'); c.fillRect(0, 0, 10, 4);
console.error('boom');
</script><script>throw new Error('thrown on load');</script></body></html>"""


def test_find_chromium_order(monkeypatch, tmp_path):
    exe = tmp_path / "my-chromium"
    exe.write_text("")
    monkeypatch.setenv("DFL_CHROMIUM", str(exe))
    assert browser.find_chromium() == str(exe)
    monkeypatch.setenv("DFL_CHROMIUM", str(tmp_path / "missing"))
    assert browser.find_chromium() is None               # a wrong DFL_CHROMIUM is not silently replaced
    monkeypatch.delenv("DFL_CHROMIUM")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for name in ("chromium-browser", "google-chrome"):
        (bindir / name).write_text("#!/bin/sh\n")
        (bindir / name).chmod(0o755)
    monkeypatch.setenv("PATH", str(bindir))
    assert browser.find_chromium() == str(bindir / "chromium-browser")   # the first of the names found
    (bindir / "chromium").write_text("#!/bin/sh\n")
    (bindir / "chromium").chmod(0o755)
    assert browser.find_chromium() == str(bindir / "chromium")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert browser.find_chromium() is None
    monkeypatch.setenv("DFL_CHROMIUM", "")
    assert browser.find_chromium() is None                # empty: not set


def test_no_chromium_is_an_error(monkeypatch, tmp_path):
    pytest.importorskip("playwright.sync_api")
    monkeypatch.setattr(browser, "find_chromium", lambda: None)
    with pytest.raises(RuntimeError, match="no Chromium found"):
        browser.check_page(tmp_path / "x.html")


def test_check_page_reports_what_the_page_holds(need_browser, tmp_path, monkeypatch):
    import tempfile

    from PIL import Image

    profiles = []
    mkdtemp = tempfile.mkdtemp
    monkeypatch.setattr(browser.tempfile, "mkdtemp", lambda **kw: profiles.append(mkdtemp(**kw)) or profiles[-1])
    page = tmp_path / "p.html"
    page.write_text(PAGE)
    seen = browser.check_page(page, width=640, height=480, actions=lambda p: {"title": p.title()})
    errors = seen.console_errors
    assert "boom" in errors                                            # console.error
    assert [e for e in errors if e.startswith("uncaught: ") and "thrown on load" in e]   # an uncaught exception
    assert all(e in ("boom",) or e.startswith(("uncaught: ", "Failed to load resource")) for e in errors), errors
    assert len(seen.failed_requests) >= 1
    assert all(r.startswith("http://192.0.2.1/x.png: ") for r in seen.failed_requests)
    assert any(r.endswith(": leaves the page (not offline)") for r in seen.failed_requests)
    assert seen.figures == 2
    assert seen.images == [{"id": "figA", "naturalWidth": 3, "naturalHeight": 2, "complete": True, "inFigure": True},
                           {"id": "thumb", "naturalWidth": 3, "naturalHeight": 2, "complete": True,
                            "inFigure": False}]
    assert seen.svgs == [{"id": "figB", "width": 200, "height": 100}]
    assert seen.canvases == [{"id": "cv", "width": 50, "height": 40, "inked": 40}]
    assert seen.claim_verdicts == ["agrees", "does not hold"] and seen.claim_verdicts_long == ["holds"]
    assert seen.page_height > 1500 and seen.actions == {"title": "t"}
    with Image.open(io.BytesIO(seen.screenshot)) as img:
        assert img.width == 640 and img.height == seen.page_height        # the full page
    first = browser.check_page(page, width=640, height=480, full_page=False)
    with Image.open(io.BytesIO(first.screenshot)) as img:
        assert img.size == (640, 480)                                     # the first viewport only
    assert first.actions == {}
    default = browser.check_page(page, full_page=False, actions=lambda p: {"online": p.evaluate("navigator.onLine")})
    with Image.open(io.BytesIO(default.screenshot)) as img:
        assert img.size == (1280, 800)                                    # the default viewport
    assert default.actions == {"online": False}                           # the page is loaded offline
    assert default.figures == 2 and default.claim_verdicts == ["agrees", "does not hold"]
    assert len(profiles) == 3 and not any(os.path.exists(p) for p in profiles)   # each profile removed


def test_a_page_that_does_not_finish_loading_times_out(need_browser, tmp_path, monkeypatch):
    import tempfile

    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    profiles = []
    mkdtemp = tempfile.mkdtemp
    monkeypatch.setattr(browser.tempfile, "mkdtemp", lambda **kw: profiles.append(mkdtemp(**kw)) or profiles[-1])
    page = tmp_path / "lazy.html"   # an image far below the viewport, loaded lazily: never complete
    page.write_text(f'<!doctype html><html><body><div style="height:20000px"></div>'
                    f'<img loading="lazy" alt="far" src="data:image/png;base64,{_PNG}"></body></html>')
    with pytest.raises(PlaywrightTimeout, match="Timeout 1500ms exceeded"):
        browser.check_page(page, timeout_s=1.5)
    assert len(profiles) == 1 and not os.path.exists(profiles[0])          # removed after the error too


def test_without_playwright_is_an_error(monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)          # import fails
    with pytest.raises(RuntimeError, match=r"the playwright Python package is needed \(pip install -e '\.\[test\]'\)"):
        browser.check_page(tmp_path / "x.html")


def test_an_empty_page_check_has_seen_nothing():
    seen = browser.PageCheck()
    assert seen.figures == 0 and seen.page_height == 0 and seen.screenshot == b""
    assert seen.console_errors == seen.failed_requests == seen.images == seen.svgs == seen.canvases == []
    assert seen.claim_verdicts == seen.claim_verdicts_long == [] and seen.actions == {}
    assert browser.PageCheck().images is not seen.images                  # each its own list


def test_flags_keep_chromium_offline_and_headless():
    assert browser.CHROMIUM_ARGS[0] == "--headless" and "--no-sandbox" in browser.CHROMIUM_ARGS
    assert "--disable-background-networking" in browser.CHROMIUM_ARGS
