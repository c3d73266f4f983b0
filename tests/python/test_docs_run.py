"""The docs that promise to run, run: every ```sh block of the getting-started and tuning pages
(except those marked `<!-- doc-test: skip ... -->`) runs in order, in an empty directory, with
.venv/bin and build/bin on PATH, under `bash -euo pipefail`. And the parameter page names every key."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rangeslam.native import binary, repo_root

DOCS = repo_root() / "docs"
SKIP = "<!-- doc-test: skip"


def sh_blocks(text: str) -> tuple[list[str], int]:
    """The runnable ```sh blocks of a page and the number of skipped ones."""
    blocks, skipped, skip_next, cur = [], 0, False, None
    for line in text.splitlines():
        if cur is None:
            if line.startswith(SKIP):
                skip_next = True
            elif line.strip() == "```sh":
                cur = []
            elif line.strip():
                skip_next = False
            continue
        if line.strip() == "```":
            if skip_next:
                skipped += 1
            else:
                blocks.append("\n".join(cur))
            cur, skip_next = None, False
        else:
            cur.append(line)
    assert cur is None, "unterminated code block"
    return blocks, skipped


def test_block_extraction_honours_skip_markers():
    text = "a\n<!-- doc-test: skip (x) -->\n```sh\nmake test\n```\n\n```sh\necho 1\necho 2\n```\n```text\nno\n```\n"
    assert sh_blocks(text) == (["echo 1\necho 2"], 1)


def _run_page(page: str, tmp_path: Path, want_blocks: int, timeout_s: float) -> str:
    blocks, _ = sh_blocks((DOCS / page).read_text())
    assert len(blocks) == want_blocks
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), str(binary("rs_run").parent), env["PATH"]])
    script = "\n".join(f"echo '### block {i + 1}'\n{b}" for i, b in enumerate(blocks))
    # own process group: a background program of a failed block goes with it
    proc = subprocess.Popen(["bash", "-euo", "pipefail", "-c", script], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        out, err = "", f"timed out after {timeout_s} s"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == 0, f"{page} failed:\n{out[-3000:]}\n{err[-3000:]}"
    assert out.count("### block") == want_blocks
    return out


def test_getting_started_runs(tmp_path: Path):
    out = _run_page("getting-started.md", tmp_path, 3, 120)
    assert "tum trajectory out/apt/traj.tum (601 poses)" in out
    m = re.search(r"chamfer_mean_m: ([0-9.]+)", out)
    assert m and float(m.group(1)) < 0.1
    assert (tmp_path / "out/apt/overlay.png").stat().st_size > 1000


def test_tune_a_sensor_runs(tmp_path: Path):
    out = _run_page("tune-a-sensor.md", tmp_path, 5, 170)
    assert "verified" in out and '"commit","seq":1' in out
    assert "profile_slots.bin" in out and "map.gen2.pgm" in out  # the device switched to the pushed profile
    tuned = (tmp_path / "out/tuned.yaml").read_text()
    assert "sensor: sim_lidar" in tuned and "trials: 4" in tuned
    assert (tmp_path / "out/report").is_dir()


def test_parameter_page_names_every_key():
    proc = subprocess.run([str(binary("rs_run")), "--list-keys"], capture_output=True, text=True, check=True)
    keys = [ln.split("\t")[1] for ln in proc.stdout.splitlines() if ln.strip()]
    assert len(keys) > 60
    rows = re.findall(r"^\| `([^`]+)` \| (u32|f32) \|", (DOCS / "parameters.md").read_text(), flags=re.MULTILINE)
    assert [k for k, _ in rows] == keys


@pytest.mark.parametrize("page", ["getting-started.md", "tune-a-sensor.md", "parameters.md", "ros.md",
                                  "porting-a-board.md", "writing-a-driver.md"])
def test_pages_link_to_files_that_exist(page: str):
    text = (DOCS / page).read_text()
    for ref in re.findall(r"\b((?:docs|boards|drivers|host_tools|lib|tests)/[\w./-]+\.(?:md|h|c|py|toml))", text):
        assert (repo_root() / ref).exists(), f"{page} names {ref}, which does not exist"
