"""`rangeslam run --live`: the page in headless Chromium while a log plays. It loads, its map image
changes as the log plays, its state updates at least once a second, it draws the loop closures, and
at the end its counters are the run's final report. The screenshot is docs/live-view.png when
RANGESLAM_LIVE_SCREENSHOT names that file."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _browser import Session, chromium

PY = [sys.executable, "-m", "rangeslam.cli"]

# what the page shows, read from its DOM, and a hash of the map image it displays
SAMPLE_JS = """(() => {
  const s = window.liveState || {}, img = window.liveMapImage;
  let hash = 0;
  if (img && img.complete && img.naturalWidth) {
    const c = document.createElement("canvas");
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext("2d"); g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    for (let i = 0; i < d.length; i += 4) hash = (hash * 31 + d[i]) | 0;
    hash = c.width + "x" + c.height + ":" + hash;
  }
  const t = id => document.getElementById(id).textContent;
  return {seq: s.seq || 0, finished: !!s.finished, done: s.done || 0, total: s.total || 0, hash,
          loops_drawn: (s.loops || []).length, status: t("status"),
          dom: {done: t("done"), total: t("total"), nodes: t("nodes"), submaps: t("submaps"),
                loop_closures: t("loop_closures"), optimizations: t("optimizations"), health: t("health")}};
})()"""


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("live") / "apt"
    subprocess.run([*PY, "sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(out),
                    "--seed", "7", "--duration", "60", "--quiet"], check=True)
    return out / "log.carmen"


def _report(stdout: str) -> dict[str, str]:
    """The figures of rs_run's report that the page shows."""
    def field(name: str) -> str:
        return re.search(rf"^{name} +(\S+)", stdout, re.MULTILINE).group(1)

    return {"done": field("scans"), "total": field("scans"), "nodes": field("nodes"), "submaps": field("submaps"),
            "loop_closures": field("loop closures"), "optimizations": field("optimizations"),
            "health": field("health")}


def test_live_page_follows_the_run(sim_log: Path, tmp_path: Path) -> None:
    if chromium() is None:
        pytest.skip("chromium is not installed (make deps installs it)")
    proc = subprocess.Popen([*PY, "run", "--log", str(sim_log), "--map-out", str(tmp_path / "map.pgm"),
                             "--live", "0", "--pace", "5", "--live-hold", "120"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        url = re.match(r"live view +(http://127\.0\.0\.1:\d+/)$", first.strip())
        assert url, first + proc.stderr.read() if proc.poll() is not None else first
        samples: list[tuple[float, dict]] = []
        with Session(1280, 780) as page:
            page.navigate(url.group(1))
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline:
                s = page.evaluate(SAMPLE_JS)
                samples.append((time.monotonic(), s))
                if s["finished"] and s["hash"]:
                    break
                time.sleep(0.25)
            final = samples[-1][1]
            assert final["finished"], f"the page never showed the end: {final}"
            time.sleep(0.5)  # the final map image decodes and is drawn
            final = page.evaluate(SAMPLE_JS)
            shot = page.screenshot()
            errors = page.script_errors()
        proc.send_signal(signal.SIGINT)  # ends the hold early
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert not errors, errors
    running = [(t, s) for t, s in samples if s["seq"] > 0 and not s["finished"]]
    assert len(running) >= 8, f"only {len(running)} samples while mapping"
    # the map image changes while the log plays
    hashes = {s["hash"] for _, s in running if s["hash"]}
    assert len(hashes) >= 3, hashes
    # at least one new state a second while mapping
    span = running[-1][0] - running[0][0]
    seqs = {s["seq"] for _, s in running}
    assert span > 3.0 and (len(seqs) - 1) / span >= 1.0, (len(seqs), span)
    dones = [s["done"] for _, s in running]
    assert dones == sorted(dones) and dones[0] < dones[-1] < running[-1][1]["total"]
    # at the end the page's counters are the run's report
    assert final["dom"] == _report(out), (final["dom"], out)
    assert final["status"] == "finished" and int(final["dom"]["loop_closures"]) > 0
    assert final["loops_drawn"] == int(final["dom"]["loop_closures"])
    assert shot[:8] == b"\x89PNG\r\n\x1a\n" and len(shot) > 20000
    target = os.environ.get("RANGESLAM_LIVE_SCREENSHOT")
    if target:
        Path(target).write_bytes(shot)
