"""report.html: content, self-containment, the same data as report.md and summary.json, `dfl report DIR`."""

import copy
import json
import re
from html.parser import HTMLParser

import pytest

from dfl.cli import main
from dfl.report import html as rh


class _Page(HTMLParser):
    """Claims-table rows (verdicts per column), images, scripts, links and external references of a page."""

    def __init__(self):
        super().__init__()
        self.in_claims = False
        self.rows = []
        self.imgs = []
        self.links = []
        self.figures = []
        self.meta = {}

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and a.get("id") == "claims-table":
            self.in_claims = True
        if self.in_claims and tag == "tr" and "claim" in (a.get("class") or ""):
            self.rows.append({"id": a.get("data-id")})
        if self.in_claims and tag == "span" and "data-verdict" in a:
            self.rows[-1]["verdict"] = a["data-verdict"]
            self.rows[-1]["class"] = a["class"]
        if self.in_claims and tag == "span" and "data-verdict-long" in a:
            self.rows[-1]["verdict_long"] = a["data-verdict-long"]
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        if tag == "figure":
            self.figures.append(a.get("id"))
        if tag in ("link", "script") and (a.get("href") or a.get("src")):
            self.links.append(a.get("href") or a.get("src"))
        if tag == "meta" and a.get("name"):
            self.meta[a["name"]] = a.get("content", "")

    def handle_endtag(self, tag):
        if tag == "table":
            self.in_claims = False


def _parse(text):
    page = _Page()
    page.feed(text)
    return page


def test_reproduce_writes_report_html_from_summary(short_reproduce):
    out, result = short_reproduce
    assert "report.html" in result.files
    text = (out / "report.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    page = _parse(text)
    assert page.meta["generator"].startswith(rh.GENERATOR)
    assert len(page.rows) == len(summary["claims"]) == len(result.claims)
    assert [r["verdict"] for r in page.rows] == [c["verdict"] for c in summary["claims"]]
    by_verdict = {r["verdict"]: r["class"] for r in page.rows}
    assert "good" in by_verdict["agrees"] and "bad" in by_verdict["does not hold"]
    assert "warn" in by_verdict["differs in the 4th decimal"]
    # every figure of the directory is on the page, embedded, with its caption from summary.json
    figs = sorted(p.name for p in out.glob("fig*.png"))
    assert sorted(page.figures) == figs == sorted(summary["figures"])
    assert all(s.startswith("data:image/png;base64,") for s in page.imgs)
    assert set(page.imgs) == {"data:image/png;base64," + __import__("base64").b64encode((out / f).read_bytes()).decode()
                              for f in figs}                  # each figure's own bytes, thumbnails reuse them
    def uri(name):
        return "data:image/png;base64," + __import__("base64").b64encode((out / name).read_bytes()).decode()

    assert page.imgs.count(uri("fig14_long_horizon.png")) == 2   # the key finding's two thumbnails: the growth
    assert page.imgs.count(uri("fig13_z_plane.png")) == 2        # and the pole outside the unit circle
    assert page.imgs.count(uri("fig09_motor_voltages.png")) == 1
    long_verdict = summary["runs"]["digital_tustin_long"]["verdict"]
    assert f"Over the long horizon ({summary['runs']['digital_tustin_long']['duration_s']:g} s) the Tustin run is " \
           f"{long_verdict}" in text
    assert 'class="key-finding"' in text                      # the Tustin loop is unstable on the driven arm
    for name, caption in summary["figures"].items():
        assert caption and rh._environment().from_string("{{ c }}").render(c=caption) in text, name
    # the sections a reader needs, in order
    order = [text.index(f'id="{s}"') for s in ("summary", "design", "claims", "figures", "drive", "sensitivity",
                                               "runs", "parameters", "provenance")]
    assert order == sorted(order)
    assert "x1.051 per sample" in text or "x1.05" in text    # the drive-loop finding with its number
    for kind in ("sourced", "derived", "assumed"):
        assert f'class="kind {kind}"' in text


def test_page_is_self_contained_and_small(short_reproduce):
    out, _ = short_reproduce
    text = (out / "report.html").read_text()
    page = _parse(text)
    assert page.links == []                                   # no external stylesheet or script
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "@import" not in text and "url(http" not in text
    assert not re.search(r"object at 0x|built-in method|Undefined", text)   # no Python object leaked into the page
    size = (out / "report.html").stat().st_size
    assert 100e3 < size < 3e6, size


def test_markdown_and_html_come_from_the_same_data(short_reproduce):
    out, _ = short_reproduce
    summary = json.loads((out / "summary.json").read_text())
    md = (out / "report.md").read_text()
    for name, caption in summary["figures"].items():
        assert f"- `{name}`: {caption}" in md
    for c in summary["claims"]:
        assert c["claim"] in md and f"**{c['verdict']}**" in md


def test_dfl_report_renders_again_without_simulating(short_reproduce, tmp_path, monkeypatch, capsys):
    import shutil

    import dfl.simulate as sim

    out, _ = short_reproduce
    copy_dir = tmp_path / "copy"
    shutil.copytree(out, copy_dir)
    before = (copy_dir / "report.html").read_text()
    (copy_dir / "report.html").unlink()
    for name in ("simulate_digital", "simulate_continuous"):
        monkeypatch.setattr(sim, name, lambda *a, **k: pytest.fail("dfl report simulated"))
    assert main(["report", str(copy_dir)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert (copy_dir / "report.html").read_text() == before    # the same page from summary.json alone
    assert main(["report", str(copy_dir)]) == 0                # its own page may be replaced


def test_dfl_report_refuses_what_dfl_did_not_write(short_reproduce, tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no summary.json" in capsys.readouterr().err
    (tmp_path / "summary.json").write_text((short_reproduce[0] / "summary.json").read_text())
    (tmp_path / "report.html").write_text("<p>my own notes</p>")
    assert main(["report", str(tmp_path)]) == 2
    assert "not written by dfl" in capsys.readouterr().err
    assert (tmp_path / "report.html").read_text() == "<p>my own notes</p>"
    (tmp_path / "summary.json").write_text("[1, 2")
    (tmp_path / "report.html").unlink()
    assert main(["report", str(tmp_path)]) == 2
    assert "not a readable summary.json" in capsys.readouterr().err
    assert not (tmp_path / "report.html").exists()


def test_claims_with_both_horizons(short_reproduce):
    """The claims contract of summary.json: id, claim, paper, ours, verdict, verdict_long, why."""
    out, _ = short_reproduce
    summary = copy.deepcopy(json.loads((out / "summary.json").read_text()))
    claims = []
    for i, c in enumerate(summary["claims"]):
        long_ = None if i < 3 else ("does not hold: saturates from 2.12 s" if i % 2 else "holds")
        claims.append({"id": c.get("key", f"c{i}"), "claim": c["claim"], "paper": c["paper"], "ours": c["ours"],
                       "verdict": c["verdict"], "verdict_long": long_, "why": f"because {i}",
                       "stops_holding_s": 2.125 if long_ and long_.startswith("does not") else None})
    summary["claims"] = claims
    text = rh.render_report_html(summary, out)
    page = _parse(text)
    assert "verdict, long horizon" in text
    assert len(page.rows) == len(claims)
    assert [r["verdict"] for r in page.rows] == [c["verdict"] for c in claims]
    assert [r["verdict_long"] for r in page.rows] == [c["verdict_long"] or "-" for c in claims]
    assert [r["id"] for r in page.rows] == [c["id"] for c in claims]
    assert "because 5" in text and "over the long horizon" in text
    assert text.count("stops holding at t = 2.12 s") == sum(1 for c in claims if c["stops_holding_s"])


def test_verdict_classes():
    assert rh.verdict_class("agrees") == rh.verdict_class("holds") == "good"
    assert rh.verdict_class("does not hold") == "bad"
    assert rh.verdict_class("does not hold: saturates from 2.12 s") == "bad"
    assert rh.verdict_class("differs in the 4th decimal") == rh.verdict_class("incomplete") == "warn"
    assert rh.verdict_class("holds until 2.12 s") == "warn"
    assert rh.verdict_class(None) == rh.verdict_class("") == "none"


def test_old_summary_without_captions_still_renders(short_reproduce):
    out, _ = short_reproduce
    summary = json.loads((out / "summary.json").read_text())
    for key in ("figures", "parameters", "study", "generated"):
        summary.pop(key)
    page = _parse(rh.render_report_html(summary, out))
    assert len(page.figures) == len(list(out.glob("fig*.png")))
    assert len(page.rows) == len(summary["claims"])


def test_readme_shows_the_report_screenshot():
    from pathlib import Path

    from PIL import Image

    root = Path(__file__).resolve().parents[2]
    assert "](docs/report.png)" in (root / "README.md").read_text()
    assert "tools/screenshot_report.py" in (root / "README.md").read_text()
    assert (root / "tools" / "screenshot_report.py").is_file()
    with Image.open(root / "docs" / "report.png") as img:
        assert img.width == 1280 and img.height >= 800


def test_template_ships_with_the_package():
    import fnmatch
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    globs = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["dfl"]
    package = root / "src" / "dfl"
    templates = [p.relative_to(package).as_posix() for p in (package / "report" / "templates").iterdir()]
    assert templates
    for t in templates:
        assert any(fnmatch.fnmatch(t, g) for g in globs), (t, globs)


def test_dfl_report_keeps_the_manifest(short_reproduce, tmp_path):
    import shutil

    from dfl._io import MANIFEST, read_manifest

    out, _ = short_reproduce
    assert "report.html" in read_manifest(out)["files"]          # reproduce wrote it with its other files
    d = tmp_path / "old"
    shutil.copytree(out, d)
    (d / "report.html").unlink()
    m = read_manifest(d)
    m["files"].remove("report.html")                              # a directory from before report.html
    (d / MANIFEST).write_text(json.dumps(m))
    assert main(["report", str(d)]) == 0
    assert "report.html" in read_manifest(d)["files"]
    assert set(read_manifest(d)["files"]) == set(m["files"]) | {"report.html"}


def test_compare_writes_and_rerenders_its_page(short_compare, capsys):
    out = short_compare
    data = json.loads((out / "compare.json").read_text())
    text = (out / "report.html").read_text()
    assert _parse(text).meta["generator"].startswith(rh.GENERATOR)
    assert text.count('<tr class="run">') == len(data["runs"])
    for s in data["findings"]["sentences"]:
        assert rh._environment().from_string("{{ s }}").render(s=s) in text
    assert sorted(_parse(text).figures) == sorted(p.name for p in out.glob("fig*.png"))
    (out / "report.html").unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").read_text() == text
    assert "wrote" in capsys.readouterr().out


def test_dfl_report_of_a_dfl_simulate_directory_says_it_has_no_page(tmp_path, capsys):
    """`dfl report DIR` of a `dfl simulate --out DIR` directory (its summary.json is one run's) wrote
    an empty "dfl reproduce" page: Robot None, 0 claims, no figures though the run drew four. It now
    stops with a message naming the command that wrote DIR and the ones whose pages it renders."""
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "0.1", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert "dfl simulate" in err and "dfl reproduce, dfl sweep or dfl compare" in err, err
    assert not (out / "report.html").exists()
