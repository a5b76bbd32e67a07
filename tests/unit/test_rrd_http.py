"""services/common/rrd_http.py: the recordings `reach view --web` serves to the web viewer, over
a real loopback HTTP server."""

from __future__ import annotations

import urllib.error
import urllib.request

import pytest

from reach.services.common.rrd_http import RecordingServer


def get(url: str, method: str = "GET"):
    return urllib.request.urlopen(urllib.request.Request(url, method=method), timeout=10)


def test_serves_exactly_the_given_recordings_with_cors(tmp_path):
    a, b = tmp_path / "run" / "recording.rrd", tmp_path / "other.rrd"
    a.parent.mkdir()
    a.write_bytes(bytes(range(256)) * 5000)  # 1.28 MB: more than one copy buffer
    b.write_bytes(b"RRF2" + bytes(10))
    (tmp_path / "run" / "report.md").write_text("not served")
    with RecordingServer([a, b]) as srv:
        assert srv.urls == [f"http://127.0.0.1:{srv.port}/0/recording.rrd", f"http://127.0.0.1:{srv.port}/1/other.rrd"]
        with get(srv.urls[0]) as r:
            assert r.read() == a.read_bytes()
            # the viewer's page comes from another port: without this header the browser refuses the bytes
            assert r.headers["Access-Control-Allow-Origin"] == "*"
            assert int(r.headers["Content-Length"]) == a.stat().st_size
        with get(srv.urls[1], "HEAD") as r:
            assert r.read() == b"" and int(r.headers["Content-Length"]) == 14
        base = f"http://127.0.0.1:{srv.port}"
        for path in ("/0/report.md", "/run/report.md", "/0/../run/report.md", "/", "/2/recording.rrd",
                     "/0/%2e%2e/report.md"):
            with pytest.raises(urllib.error.HTTPError) as e:
                get(base + path)
            assert e.value.code == 404, path
        a.unlink()  # a recording removed while served: 404, and the server goes on
        with pytest.raises(urllib.error.HTTPError) as e:
            get(srv.urls[0])
        assert e.value.code == 404
        with get(srv.urls[1]) as r:
            assert r.read() == b.read_bytes()
    with pytest.raises(urllib.error.URLError):  # closed: nothing listens any more
        get(srv.urls[1])
