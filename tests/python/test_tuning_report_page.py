"""The tune-profile --report page in a real headless browser (Debian's chromium): it loads without
errors, every image decodes and every link resolves, and its screenshot is not blank. The checker
itself is shown to catch a broken page and a blank one."""

from __future__ import annotations

import io
from pathlib import Path

import _browser
import numpy as np
import pytest
from _box_world import BOX_SLAM, write_box_files
from PIL import Image
from rangeslam.tuning.cli import main

pytestmark = pytest.mark.skipif(_browser.chromium() is None,
                                reason="chromium is not installed (`make deps` installs it: APT_EXTRA in "
                                       "mk/report_page.mk)")
W, H = 1200, 1600


def _pixels(png: bytes) -> np.ndarray:
    img = Image.open(io.BytesIO(png))
    assert img.size == (W, H)
    return np.asarray(img.convert("L"), float)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny study of the box runner (4 runs of ~2 s, real evaluator: plots, tables, overlay)."""
    d = tmp_path_factory.mktemp("report")
    write_box_files(d)
    cmd = "{python} " + str(BOX_SLAM) + " {profile} {log} {map_base}"
    assert main(["--space", str(d / "space.yaml"), "--data", str(d / "D.yaml"), "--budget", "3", "--out",
                 str(d / "P.yaml"), "--runner", cmd, "--render-template", str(d / "box.lua.in"), "--quiet",
                 "--report", str(d / "rep")]) == 0
    return d / "rep" / "report.html"


def test_report_page_loads_clean_with_every_image_and_link(report: Path) -> None:
    r = _browser.check_page(report, W, H)
    assert r.errors == []
    assert r.title == "Tuning report: box3 on room"
    names = [Path(i["src"]).name for i in r.images]
    assert names == ["best_error.png", "rolling_median.png", "overlay_best.png"]
    for img in r.images:
        # decoded at the size of the file on disk
        assert (img["width"], img["height"]) == Image.open(report.parent / Path(img["src"]).name).size
    anchors = [h.split("#", 1)[1] for h in r.links if "#" in h]
    # one contents entry per section (a run with failed trials has one more)
    sections = [ln for ln in report.with_suffix(".md").read_text().splitlines() if ln.startswith("## ")]
    assert len(anchors) == len(sections) >= 5
    assert {"convergence", "table-i-parameters", "table-ii-error-per-dataset-m", "best-map-on-the-ground-truth",
            "ten-best-trials"} <= set(anchors)
    assert report.with_suffix(".md").as_uri() in r.links
    assert r.text_chars > 500
    px = _pixels(r.screenshot_png)
    # a rendered page: real contrast, and more than a few stray pixels away from the white background
    assert px.std() > 20.0
    assert (px < 200).mean() > 0.02


def test_checker_reports_a_broken_page(tmp_path: Path) -> None:
    (tmp_path / "ok.png").write_bytes(_png(np.zeros((4, 4), np.uint8)))
    (tmp_path / "bad.png").write_bytes(b"not a png")
    (tmp_path / "page.html").write_text(
        "<!DOCTYPE html><html><head><title>broken</title></head><body><h1 id='top'>x</h1>"
        "<img src='ok.png'><img src='missing.png'><img src='bad.png'>"
        "<a href='#top'>ok</a><a href='#nowhere'>anchor</a><a href='gone.md'>file</a>"
        "<a href='ok.png'>ok</a>"
        "<script>console.error('bad thing'); undefinedFunction();</script></body></html>")
    r = _browser.check_page(tmp_path / "page.html", W, H)
    text = "\n".join(r.errors)
    assert f"image did not load: {(tmp_path / 'missing.png').as_uri()}" in r.errors
    assert f"image did not load: {(tmp_path / 'bad.png').as_uri()}" in r.errors
    assert f"image did not load: {(tmp_path / 'ok.png').as_uri()}" not in r.errors
    assert f"link to a missing anchor: {(tmp_path / 'page.html').as_uri()}#nowhere" in r.errors
    assert f"link to a missing file: {(tmp_path / 'gone.md').as_uri()}" in r.errors
    assert "console error: bad thing" in r.errors
    assert "script error: ReferenceError: undefinedFunction is not defined" in text
    assert "load failed: net::ERR_FILE_NOT_FOUND" in text


def test_blank_page_has_no_pixel_variance(tmp_path: Path) -> None:
    (tmp_path / "blank.html").write_text("<!DOCTYPE html><html><head><title>b</title></head><body></body></html>")
    r = _browser.check_page(tmp_path / "blank.html", W, H)
    assert r.errors == [] and r.images == [] and r.links == []
    assert _pixels(r.screenshot_png).std() < 1.0


def _png(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()
