"""Loads a page in headless Chromium over the DevTools protocol (--remote-debugging-pipe: NUL-separated
JSON on fds 3 and 4, so no websocket client is needed) and reports what a reader would hit: script
errors, console errors, failed loads, images that did not decode, links to nothing; plus a screenshot."""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self
from urllib.parse import unquote, urlparse

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars")

# Every image and link of the page, as the browser resolved them.
_PAGE_JS = """JSON.stringify({
  title: document.title,
  images: [...document.images].map(i => ({src: i.currentSrc || i.src, complete: i.complete,
                                          width: i.naturalWidth, height: i.naturalHeight})),
  links: [...document.links].map(a => a.href),
  ids: [...document.querySelectorAll('[id]')].map(e => e.id),
  text: document.body ? document.body.innerText.length : 0
})"""


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass
class PageReport:
    url: str
    title: str = ""
    images: list[dict[str, Any]] = field(default_factory=list)
    links: list[str] = field(default_factory=list)
    text_chars: int = 0
    errors: list[str] = field(default_factory=list)  # everything that is wrong, one line each
    screenshot_png: bytes = b""


class _Pipe:
    def __init__(self, write_fd: int, read_fd: int, timeout_s: float) -> None:
        self.w, self.r, self.timeout_s = write_fd, read_fd, timeout_s
        self.buf = b""
        self.next_id = 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict[str, Any] | None = None, session: str | None = None) -> int:
        self.next_id += 1
        msg: dict[str, Any] = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        return self.next_id

    def _read_one(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.r], [], [], left)[0]:
                raise TimeoutError("the browser did not answer in time")
            chunk = os.read(self.r, 1 << 20)
            if not chunk:
                raise RuntimeError("the browser closed the DevTools pipe")
            self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict[str, Any] | None = None, session: str | None = None) -> dict[str, Any]:
        mid = self.send(method, params, session)
        deadline = time.monotonic() + self.timeout_s
        while True:
            msg = self._read_one(deadline)
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_event(self, method: str, session: str | None = None) -> dict[str, Any]:
        deadline = time.monotonic() + self.timeout_s
        for ev in self.events:
            if ev.get("method") == method and ev.get("sessionId") == session:
                return ev
        while True:
            msg = self._read_one(deadline)
            self.events.append(msg)
            if msg.get("method") == method and msg.get("sessionId") == session:
                return msg


def _high_fd(fd: int) -> int:
    """A copy of fd numbered 10 or above, so dup2 onto 3 and 4 cannot clobber it."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return new


def _link_problem(href: str, ids: set[str], page: Path) -> str | None:
    u = urlparse(href)
    if u.scheme == "file":
        target = Path(unquote(u.path))
        if not target.exists():
            return f"link to a missing file: {href}"
        if u.fragment and target.resolve() == page.resolve() and u.fragment not in ids:
            return f"link to a missing anchor: {href}"
        return None
    if u.scheme in ("http", "https", "mailto"):
        return None  # not fetched: the check runs offline
    return f"link with an unexpected scheme: {href}"


def check_page(page: Path, width: int = 1200, height: int = 1600, timeout_s: float = 30.0) -> PageReport:
    """Loads page (a local HTML file), waits for its load event, and reports every problem."""
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium is not installed")
    page = Path(page).resolve()
    url = page.as_uri()
    report = PageReport(url)
    cmd_r, cmd_w = (_high_fd(f) for f in os.pipe())
    res_r, res_w = (_high_fd(f) for f in os.pipe())

    def child_fds() -> None:
        os.dup2(cmd_r, 3)
        os.dup2(res_w, 4)

    with tempfile.TemporaryDirectory(prefix="rs-chromium-") as profile:
        proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
                                 "--remote-debugging-pipe", "about:blank"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                preexec_fn=child_fds, pass_fds=(3, 4))  # noqa: PLW1509 - no threads here; fds 3 and 4 are fixed by chromium
        os.close(cmd_r)
        os.close(res_w)
        pipe = _Pipe(cmd_w, res_r, timeout_s)
        try:
            target = pipe.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            sid = pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                pipe.call(f"{domain}.enable", session=sid)
            pipe.call("Emulation.setDeviceMetricsOverride",
                      {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}, sid)
            nav = pipe.call("Page.navigate", {"url": url}, sid)
            if nav.get("errorText"):
                report.errors.append(f"navigation failed: {nav['errorText']}")
            else:
                pipe.wait_event("Page.loadEventFired", sid)
                doc = json.loads(pipe.call("Runtime.evaluate", {"expression": _PAGE_JS, "returnByValue": True},
                                           sid)["result"]["value"])
                report.title, report.images, report.links = doc["title"], doc["images"], doc["links"]
                report.text_chars = int(doc["text"])
                shot = pipe.call("Page.captureScreenshot", {"format": "png"}, sid)
                report.screenshot_png = base64.b64decode(shot["data"])
                for img in report.images:
                    if not img["complete"] or img["width"] == 0:
                        report.errors.append(f"image did not load: {img['src']}")
                ids = set(doc["ids"])
                report.errors += [p for p in (_link_problem(h, ids, page) for h in report.links) if p]
            for ev in pipe.events:
                if ev.get("sessionId") != sid:
                    continue
                m, p = ev.get("method"), ev.get("params", {})
                if m == "Runtime.exceptionThrown":
                    d = p["exceptionDetails"]
                    report.errors.append(f"script error: {d.get('exception', {}).get('description', d.get('text'))}")
                elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                    report.errors.append("console error: " + " ".join(str(a.get("value", a.get("description")))
                                                                      for a in p.get("args", [])))
                elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
                    report.errors.append(f"browser error: {p['entry'].get('text')} {p['entry'].get('url', '')}")
                elif m == "Network.loadingFailed" and not p.get("canceled"):
                    report.errors.append(f"load failed: {p.get('errorText')} (request {p.get('requestId')})")
            try:
                pipe.send("Browser.close")
            except OSError:
                pass
        finally:
            os.close(cmd_w)
            os.close(res_r)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return report


class Session:
    """One headless Chromium page kept open, for pages that change after they load (a live view):
    navigate, then evaluate expressions and take screenshots as often as needed."""

    def __init__(self, width: int = 1280, height: int = 800, timeout_s: float = 30.0) -> None:
        exe = chromium()
        if exe is None:
            raise FileNotFoundError("chromium is not installed")
        self.width, self.height = width, height
        self._profile = tempfile.TemporaryDirectory(prefix="rs-chromium-")
        cmd_r, cmd_w = (_high_fd(f) for f in os.pipe())
        res_r, res_w = (_high_fd(f) for f in os.pipe())

        def child_fds() -> None:
            os.dup2(cmd_r, 3)
            os.dup2(res_w, 4)

        self.proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={self._profile.name}",
                                      f"--window-size={width},{height}", "--remote-debugging-pipe", "about:blank"],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     preexec_fn=child_fds, pass_fds=(3, 4))  # noqa: PLW1509 - fds 3 and 4 are fixed by chromium
        os.close(cmd_r)
        os.close(res_w)
        self._fds = (cmd_w, res_r)
        self.pipe = _Pipe(cmd_w, res_r, timeout_s)
        target = self.pipe.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.sid = self.pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime"):
            self.pipe.call(f"{domain}.enable", session=self.sid)
        self.pipe.call("Emulation.setDeviceMetricsOverride",
                       {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}, self.sid)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def navigate(self, url: str) -> None:
        nav = self.pipe.call("Page.navigate", {"url": url}, self.sid)
        if nav.get("errorText"):
            raise RuntimeError(f"navigation to {url} failed: {nav['errorText']}")
        self.pipe.wait_event("Page.loadEventFired", self.sid)

    def evaluate(self, expression: str) -> Any:
        res = self.pipe.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                  "awaitPromise": True}, self.sid)
        if "exceptionDetails" in res:
            raise RuntimeError(f"script error: {res['exceptionDetails'].get('text')}")
        return res["result"].get("value")

    def script_errors(self) -> list[str]:
        """Uncaught exceptions and console errors seen so far."""
        out = []
        for ev in self.pipe.events:
            m, p = ev.get("method"), ev.get("params", {})
            if ev.get("sessionId") != self.sid:
                continue
            if m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append(f"script error: {d.get('exception', {}).get('description', d.get('text'))}")
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console error: " + " ".join(str(a.get("value", a.get("description")))
                                                        for a in p.get("args", [])))
        return out

    def screenshot(self) -> bytes:
        return base64.b64decode(self.pipe.call("Page.captureScreenshot", {"format": "png"}, self.sid)["data"])

    def close(self) -> None:
        try:
            self.pipe.send("Browser.close")
        except OSError:
            pass
        for fd in self._fds:
            os.close(fd)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._profile.cleanup()
