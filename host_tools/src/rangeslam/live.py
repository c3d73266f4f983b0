"""The live view of `rangeslam run --live`: a local web page that shows the map, the trajectory, the
loop closures and the health counters while the core maps.

rs_run writes snapshots into a folder (--live-dir: map.pgm and state.json, each replaced whole
by a rename, every --live-period seconds and once after the final optimisation); this module
serves that folder over HTTP on 127.0.0.1 with the page (data/live.html), which polls
/state.json twice a second and reloads /map.png when a new snapshot is there.
"""

from __future__ import annotations

import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from io import BytesIO
from pathlib import Path

from .errors import InputError

PAGE = Path(__file__).resolve().parent / "data" / "live.html"
WAITING = {"seq": 0, "done": 0, "total": 0, "finished": False, "waiting": True}


class LiveView:
    """Serves folder's snapshots on http://127.0.0.1:port/ (port 0: any free one) until close()."""

    def __init__(self, folder: Path, port: int = 0, host: str = "127.0.0.1") -> None:
        self.folder = Path(folder)
        self._png_key: tuple[int, int] | None = None
        self._png = b""
        self._lock = threading.Lock()
        view = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # the http.server interface
                path = self.path.split("?", 1)[0]
                if path in ("/", "/index.html"):
                    self._send(PAGE.read_bytes(), "text/html; charset=utf-8")
                elif path == "/state.json":
                    self._send(view.state_bytes(), "application/json")
                elif path == "/map.png":
                    png = view.map_png()
                    if png:
                        self._send(png, "image/png")
                    else:
                        self.send_error(HTTPStatus.NOT_FOUND, "no map yet")
                else:
                    self.send_error(HTTPStatus.NOT_FOUND)

            def _send(self, body: bytes, ctype: str) -> None:
                self.send_response(HTTPStatus.OK)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: object) -> None:  # quiet: the run's report is the output
                pass

        try:
            self.server = ThreadingHTTPServer((host, port), Handler)
        except OSError as exc:
            raise InputError(f"--live: cannot serve on {host}:{port}: {exc.strerror or exc}") from None
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, name="live-view", daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        host, port = self.server.server_address[:2]
        return f"http://{host}:{port}/"

    def state(self) -> dict:
        try:
            return json.loads((self.folder / "state.json").read_text())
        except (OSError, ValueError):
            return dict(WAITING)

    def state_bytes(self) -> bytes:
        return json.dumps(self.state()).encode()

    def map_png(self) -> bytes:
        """The latest map.pgm as PNG (converted once per snapshot)."""
        from PIL import Image

        from .mapserver import read_pgm

        pgm = self.folder / "map.pgm"
        try:
            st = pgm.stat()
        except OSError:
            return b""
        key = (st.st_mtime_ns, st.st_size)
        with self._lock:
            if key != self._png_key:
                try:
                    pixels, _ = read_pgm(pgm)
                except (InputError, OSError):
                    return self._png
                buf = BytesIO()
                Image.fromarray(pixels.astype("uint8"), mode="L").save(buf, format="PNG")
                self._png, self._png_key = buf.getvalue(), key
            return self._png

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)
