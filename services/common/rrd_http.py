"""Recordings served over HTTP on loopback, for rerun's web viewer (``?url=http://.../recording.rrd``).

Why not the viewer's own gRPC server (``rerun --serve-web FILE``): the web viewer then pulls the
recording message by message and ingests it between frames, and with software rendering (a
headless machine: chromium on SwiftShader) a frame takes seconds: the demo's 8.8 MB recording
settled in 38.4 and 44.3 s that way, and in 24.0, 15.7 and 15.1 s fetched as one file over HTTP,
in the same run (benchmarks/viewer_load.py, docs/benchmarks.md section viewer_load).

The server answers GET and HEAD for exactly the files it was given (``/<k>/<file name>``, k their
position) and 404 for every other path, so a run folder's other files and the rest of the disk stay
out of reach; it sends ``Access-Control-Allow-Origin: *`` because the viewer's page comes from
another port (the viewer's own HTTP server).
"""

from __future__ import annotations

import shutil
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit


class RecordingServer:
    """An HTTP server on host:port (0: a free port) for the recordings ``files``, in a daemon
    thread from construction to close(); ``urls``: the files' URLs, in order."""

    def __init__(self, files: list[Path], host: str = "127.0.0.1", port: int = 0) -> None:
        self.files = {f"/{k}/{Path(f).name}": Path(f) for k, f in enumerate(files)}
        routes = self.files

        class Handler(BaseHTTPRequestHandler):
            def _head(self) -> Path | None:
                path = routes.get(unquote(urlsplit(self.path).path))
                if path is None or not path.is_file():
                    self.send_error(404, "not a recording this server was given")
                    return None
                self.send_response(200)
                self.send_header("Content-Type", "application/octet-stream")
                self.send_header("Content-Length", str(path.stat().st_size))
                self.send_header("Access-Control-Allow-Origin", "*")
                self.end_headers()
                return path

            def do_HEAD(self) -> None:  # noqa: N802 (http.server's naming)
                self._head()

            def do_GET(self) -> None:  # noqa: N802
                if (path := self._head()) is not None:
                    with open(path, "rb") as f:
                        try:
                            shutil.copyfileobj(f, self.wfile, 1 << 20)
                        except (BrokenPipeError, ConnectionResetError):
                            pass  # the viewer's tab closed mid-transfer

            def log_message(self, *args) -> None:  # the viewer's terminal, not the requests
                pass

        self._httpd = ThreadingHTTPServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self.host, self.port = host, int(self._httpd.server_address[1])
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="rrd-http", daemon=True)
        self._thread.start()

    @property
    def urls(self) -> list[str]:
        return [f"http://{self.host}:{self.port}{route}" for route in self.files]

    def close(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()

    def __enter__(self) -> "RecordingServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
