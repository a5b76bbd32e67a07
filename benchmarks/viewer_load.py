"""Benchmark: how long rerun's web viewer takes to load a run's recording, in headless chromium.

Run: .venv/bin/python benchmarks/viewer_load.py RUN_OR_RRD [RUN_OR_RRD ...] [--interval 2.5] [--timeout 300]
         [--max-load 1.0] [--wait 900] [--figure docs/figures/viewer.png] [--no-write]

Serves the recording with `reach view --web` (what a researcher on a headless machine runs; it
must not try to open a browser), opens the printed URL in headless chromium (software rendering:
SwiftShader) driven over the DevTools protocol, and takes a screenshot every ``--interval`` s from
the navigation on. The viewer is a canvas (egui in wasm), so the page has no DOM state that says
"loaded": it counts as settled at the first of ``--stable`` consecutive screenshots that are
identical (pixel for pixel, the viewer repaints only when something changes), and not blank. The
seconds are measured from the navigation, so they include downloading and compiling the viewer's
wasm, fetching the recording (over HTTP from `reach view --web`'s file server,
services/common/rrd_http.py) and the first layout. Prints the times and the
machine's load average before and after; keeps the timestamps (timings.json), the screenshots and
the final one under --out; writes its table to docs/benchmarks.md (section viewer_load).

Waits (up to --wait s) for the 1-minute load average to drop below --max-load before it starts,
since other jobs on a shared 2-core machine slow software rendering down most.

Needs chromium (Debian: `apt-get install chromium`) and the websockets package (mujoco installs
it, through mujoco-studio; the DevTools protocol is JSON over a websocket).
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # conftest.free_port
from results import table, write_section  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIZE = (1600, 1000)  # the window, px (docs/figures/viewer.png's size)
URL = re.compile(r"web viewer at (http://127\.0\.0\.1:\d+\S*)")


def browser() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if exe := shutil.which(name):
            return exe
    sys.exit("viewer_load: no chromium on PATH (Debian: apt-get install chromium)")


def wait_for_quiet(max_load: float, wait: float) -> tuple[float, float, float]:
    """Poll the load average until its 1-minute figure is below max_load or wait s have passed."""
    t_end = time.monotonic() + wait
    while (load := os.getloadavg())[0] >= max_load and time.monotonic() < t_end:
        print(f"viewer_load: load average {load[0]:.2f} >= {max_load}: waiting", flush=True)
        time.sleep(20)
    return load


def serve(rrd: Path, port: int, log: Path, via: str = "http") -> tuple[subprocess.Popen, str]:
    """`reach view --web RRD` in its own process group; the URL it prints. via "grpc": the baseline
    that `reach view --web` replaced, the viewer's own server streaming the file over gRPC
    (`rerun --serve-web --port P RRD`, the page connecting to rerun+http://127.0.0.1:P/proxy)."""
    reach = Path(sys.executable).with_name("reach")
    # no DISPLAY and no BROWSER: were it to try to open a browser, it would fail or hang here
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "BROWSER")}
    out = open(log, "w")
    if via == "grpc":
        from urllib.parse import quote
        from conftest import free_port
        from reach.services.common import viz
        grpc = free_port()
        cmd = [viz.rerun_binary() or "rerun", "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(port),
               "--port", str(grpc), str(rrd)]
        out.write(f"web viewer at http://127.0.0.1:{port}?url={quote(f'rerun+http://127.0.0.1:{grpc}/proxy', safe='')}\n")
        out.flush()
    else:
        cmd = [str(reach), "view", "--web", "--web-port", str(port), str(rrd)]
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end:
        if m := URL.search(log.read_text()):
            break
        if proc.poll() is not None:
            sys.exit(f"viewer_load: reach view --web exited {proc.returncode}: {log.read_text().strip()}")
        time.sleep(0.2)
    else:
        sys.exit("viewer_load: reach view --web printed no URL in 60 s")
    http = m.group(1).split("?")[0]
    while time.monotonic() < t_end:  # the viewer's HTTP server answers
        try:
            urllib.request.urlopen(http, timeout=2).read(1)
            return proc, m.group(1)
        except OSError:
            time.sleep(0.3)
    sys.exit("viewer_load: the web viewer does not answer")


class DevTools:
    """The least of the DevTools protocol on one page's websocket: commands by id, events ignored."""

    def __init__(self, ws: Any) -> None:
        self.ws, self.n = ws, 0

    def call(self, method: str, timeout: float = 120, **params: Any) -> dict:
        self.n += 1
        self.ws.send(json.dumps(dict(id=self.n, method=method, params=params)))
        t_end = time.monotonic() + timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(0.1, t_end - time.monotonic())))
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})


def launch(profile: Path) -> tuple[subprocess.Popen, str]:
    """Headless chromium with WebGL on SwiftShader (no GPU here); its first page's DevTools URL."""
    proc = subprocess.Popen([browser(), "--headless=new", "--no-sandbox", "--no-first-run",
                             "--remote-debugging-port=0", f"--user-data-dir={profile}",
                             f"--window-size={SIZE[0]},{SIZE[1]}", "--use-angle=swiftshader",
                             "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    port_file, t_end = profile / "DevToolsActivePort", time.monotonic() + 60
    while not port_file.exists() or len(port_file.read_text().split()) < 2:
        if time.monotonic() > t_end or proc.poll() is not None:
            sys.exit("viewer_load: chromium did not start its DevTools server")
        time.sleep(0.2)
    port = port_file.read_text().split()[0]
    pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10))
    page = next(p for p in pages if p.get("type") == "page")
    return proc, page["webSocketDebuggerUrl"]


def stop(proc: subprocess.Popen) -> None:
    """End a process we started, with its group (chromium's renderers, rerun under reach)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def blank(png: bytes) -> bool:
    """A screenshot of (nearly) one colour: the page before the viewer paints."""
    from PIL import Image
    lo, hi = Image.open(io.BytesIO(png)).convert("L").getextrema()
    return hi - lo < 16


def measure(dt: DevTools, url: str, out: Path, interval: float, stable: int, timeout: float) -> dict:
    """Navigate, screenshot every ``interval`` s; the times (s from the navigation) of the first
    non-blank screenshot and of the first of ``stable`` identical non-blank ones in a row. A
    screenshot's time is when it came back: while the viewer's main thread is busy (decoding,
    laying out) a capture waits for it, so the state shown was reached by then."""
    dt.call("Page.enable")
    dt.call("Emulation.setDeviceMetricsOverride", width=SIZE[0], height=SIZE[1], deviceScaleFactor=1, mobile=False)
    t0 = time.monotonic()
    dt.call("Page.navigate", url=url)
    shots: list[dict] = []
    run = 0
    first_paint = settled = None
    k = 0
    t_shot = 0.0
    while time.monotonic() - t0 < timeout:
        k += 1
        # interval s after the last screenshot came back, so that identical ones in a row span at
        # least (stable - 1) * interval s even when a capture waited long for a busy viewer
        time.sleep(max(0.0, t_shot + interval - (time.monotonic() - t0)))
        t_ask = time.monotonic() - t0
        png = base64.b64decode(dt.call("Page.captureScreenshot", format="png")["data"])
        t_shot = time.monotonic() - t0
        (out / f"shot-{k:03d}.png").write_bytes(png)
        is_blank = blank(png)
        same = bool(shots) and png == (out / f"shot-{k - 1:03d}.png").read_bytes() and not is_blank
        run = run + 1 if same else 1
        shots.append(dict(k=k, t=round(t_shot, 2), blank=is_blank, same_as_previous=same,
                          capture_s=round(t_shot - t_ask, 2)))
        print(f"  {t_shot:6.1f} s  {'blank' if is_blank else ('same' if same else 'changed')}", flush=True)
        if first_paint is None and not is_blank:
            first_paint = round(t_shot, 2)
        if run >= stable:
            settled = shots[-stable]["t"]
            break
    return dict(first_paint_s=first_paint, settled_s=settled, shots=shots, final=f"shot-{k:03d}.png")


def save_figure(src: Path, dst: Path, max_bytes: int = 300_000) -> int:
    """The final screenshot as the README's figure: an adaptive palette (the viewer's flat colours
    survive it) and fewer colours until it fits max_bytes."""
    from PIL import Image
    im = Image.open(src).convert("RGB")
    for colors in (256, 128, 64):
        buf = io.BytesIO()
        im.quantize(colors=colors, method=Image.Quantize.MEDIANCUT).save(buf, "PNG", optimize=True)
        if buf.tell() <= max_bytes:
            break
    dst.write_bytes(buf.getvalue())
    return buf.tell()


def load_one(rrd: Path, out: Path, args: argparse.Namespace, via: str = "http") -> dict:
    """Wait for a quiet machine, serve ``rrd``, measure; the result, also in out/timings.json."""
    from websockets.sync.client import connect
    out.mkdir(parents=True, exist_ok=True)
    load0 = wait_for_quiet(args.max_load, args.wait)
    size_mb = rrd.stat().st_size / 1e6
    print(f"viewer_load: {rrd} ({size_mb:.1f} MB), load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    server, url = serve(rrd, args.port, out / "reach-view.log", via)
    try:
        with tempfile.TemporaryDirectory() as profile:
            chrome, ws_url = launch(Path(profile))
            try:
                with connect(ws_url, max_size=None, open_timeout=30) as ws:
                    res = measure(DevTools(ws), url, out, args.interval, args.stable, args.timeout)
            finally:
                stop(chrome)
    finally:
        stop(server)
    load1 = os.getloadavg()
    res.update(recording=str(rrd), size_mb=round(size_mb, 2), url=url, via=via, interval_s=args.interval,
               stable=args.stable, load_before=load0, load_after=load1, cores=os.cpu_count())
    (out / "timings.json").write_text(json.dumps(res, indent=1))
    settled = res["settled_s"]
    verdict = (f"not within {args.timeout:.0f} s" if settled is None
               else f"goal <= 30 s {'met' if settled <= 30 else 'missed'}")
    print(f"viewer_load: first paint {res['first_paint_s']} s, settled {settled} s ({verdict}); "
          f"load average before {load0[0]:.2f}, after {load1[0]:.2f}; screenshots in {out}", flush=True)
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", help="run folders (RUN/recording.rrd) or .rrd files, measured in turn")
    p.add_argument("--interval", type=float, default=2.5, help="s between screenshots")
    p.add_argument("--stable", type=int, default=3, help="identical screenshots in a row that mean settled")
    p.add_argument("--timeout", type=float, default=300)
    p.add_argument("--max-load", type=float, default=1.0, help="start below this 1-minute load average")
    p.add_argument("--wait", type=float, default=900, help="s to wait for it at most")
    p.add_argument("--port", type=int, default=9090, help="the web viewer's HTTP port")
    p.add_argument("--out", type=Path, default=None, help="folder for the screenshots (default: a temp one)")
    p.add_argument("--figure", type=Path, default=None,
                   help="copy the first recording's final screenshot there (<= 300 kB)")
    p.add_argument("--labels", default=None, help="the recordings' names in the table, comma-separated")
    p.add_argument("--via", default=None,
                   help="per recording, comma-separated: http (`reach view --web`, the default) or grpc (the "
                        "viewer's own gRPC stream of the file, the baseline it replaced)")
    p.add_argument("--no-write", action="store_true", help="do not write docs/benchmarks.md")
    args = p.parse_args()
    labels = args.labels.split(",") if args.labels else args.runs
    if len(labels) != len(args.runs):
        sys.exit("viewer_load: --labels names each recording once")
    vias = args.via.split(",") if args.via else ["http"] * len(args.runs)
    if len(vias) != len(args.runs) or set(vias) - {"http", "grpc"}:
        sys.exit("viewer_load: --via gives http or grpc for each recording")
    try:
        import websockets  # noqa: F401
    except ImportError:
        sys.exit("viewer_load: needs the websockets package (pip install websockets) for the DevTools protocol")
    out = args.out or Path(tempfile.mkdtemp(prefix="viewer_load-"))
    results = []
    for i, run in enumerate(args.runs):
        rrd = Path(run) / "recording.rrd" if Path(run).is_dir() else Path(run)
        results.append(load_one(rrd, out / str(i), args, vias[i]))
    if args.figure is not None:
        n = save_figure(out / "0" / results[0]["final"], args.figure)
        print(f"viewer_load: {args.figure} ({n / 1e3:.0f} kB)")
    if not args.no_write:
        rows = [[label, r["via"], f"{r['size_mb']:.1f}", r["first_paint_s"],
                 r["settled_s"] if r["settled_s"] is not None else f"> {args.timeout:.0f}",
                 f"{r['load_before'][0]:.2f} / {r['load_after'][0]:.2f}"] for label, r in zip(labels, results)]
        write_section("viewer_load", table(["recording", "served", "MB", "first paint, s", "settled, s",
                                            "load avg (1 min) before / after"], rows),
                      dict(title="rerun web viewer load time (headless chromium, SwiftShader)",
                           note=f"served: http = `reach view --web` (the file over HTTP), grpc = the viewer's own gRPC stream of the file (`rerun --serve-web FILE`, what `reach view --web` ran before); chromium {args.interval} s between "
                                f"screenshots; seconds from the navigation to the first non-blank screenshot and "
                                f"to the first of {args.stable} identical ones in a row (a screenshot's time is "
                                f"when it came back: a busy viewer delays it). The load average is the machine's "
                                f"(2 cores shared with other jobs) before the navigation and after the last "
                                f"screenshot, which includes chromium's own work. Goal: <= 30 s for the demo's "
                                f"recording (<= 20 MB)."))


if __name__ == "__main__":
    main()
