"""Does the Rerun web viewer draw a recording.rrd, and at what cost.

    nice -n 10 python benchmarks/rrd_render.py RECORDING.rrd [--png OUT.png] [--json OUT.json]

The web viewer that rerun-sdk ships (its wasm build, served from this machine by
``rr.serve_web_viewer``) is opened in headless Chromium (Debian's ``/usr/bin/chromium``,
driven by playwright; WebGL drawn by SwiftShader, Chromium's software renderer) with the
file served over HTTP from this machine (``?url=http://127.0.0.1:PORT/recording.rrd``);
every request off this machine is refused. The viewer's own state
(``WebHandle.viewer_state()``: the encoded ``GetStateResponse`` of its viewer-control API)
is read every ``--poll`` seconds: the recording is loaded when the viewer lists nothing as
still loading and its ``sim_time`` range is the same at two polls in a row. It loads in a
320x200 window (the viewer takes data in between frames, and the software renderer's
frames at 1280x800 take seconds); the window is then made 1280x800, a screenshot is
taken and its pixels are checked in the views of the run's blueprint
(rig.rerun_recording; one run, as a replay without devices writes it), found from the
time panel's separator lines and the blueprint's shares:

- each wrist time-series view (abad, exfl, supr) and the drives' grid hold coloured ink
  (the series' colours; the viewer's own chrome is grey) over at least 1 % of their area;
- the 3D view of the rig holds the legs' grey (unsaturated, darker than the grid) over at
  least 0.3 % of its area;
- the time panel's data row spans at least 90 % of the panel's width.

Printed: the time to load (page opened to loaded), the time the file's transfer took, the
viewer's ``sim_time`` range, each view's reports (what it failed to draw), the browser's
peak resident memory (every process of its own profile directory, summed, and its largest
process alone: the tab's), and each region's figure with its verdict. Exit status 1 if a
check fails, 2 if the recording did not load within ``--timeout``. The viewer's own server
(``rr.serve_web_viewer``) has no stop: it stays open until the process ends, one more for
each `render` call.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import http.server
import json
import shutil
import socket
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import psutil  # a dependency of rerun-sdk

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ("--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader")
SIZE = (1280, 800)  # the window the screenshot is taken in; the layout below is its
LOAD_SIZE = (320, 200)  # the window while loading: the software renderer's frames are cheap
TOP_BAR_PX = 36  # the viewer's top bar
MIN_INK = 0.01  # share of a plot's pixels in the series' colours
MIN_GREY = 0.003  # share of the 3D view's pixels in the legs' grey
MIN_SPAN = 0.90  # share of the time panel's width the data row spans


# ------------------------------------------------------------------ the viewer's state


def _varint(data: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _fields(data: bytes) -> list[tuple[int, int | bytes]]:
    """The (number, value) pairs of one protobuf message (varints and length-delimited)."""
    out: list[tuple[int, int | bytes]] = []
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        value: int | bytes
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 2:
            size, i = _varint(data, i)
            value, i = data[i:i + size], i + size
        elif wire in (1, 5):
            width = 8 if wire == 1 else 4
            value, i = int.from_bytes(data[i:i + width], "little"), i + width
        else:
            raise ValueError(f"protobuf wire type {wire}")
        out.append((number, value))
    return out


def _field(data: bytes, number: int) -> list:
    return [value for n, value in _fields(data) if n == number]


@dataclass
class ViewerState:
    """What the viewer says of itself (``GetStateResponse`` of viewer_control.proto, v0.41)."""

    timelines: dict[str, tuple[int, int] | None] = field(default_factory=dict)
    cursor: int | None = None  # the time cursor, on the current timeline
    loading: list[str] = field(default_factory=list)
    views: dict[str, list[str]] = field(default_factory=dict)  # name -> its reports

    @classmethod
    def decode(cls, data: bytes) -> ViewerState:
        """Field numbers as rerun 0.41 encodes them: 3 recordings (2 timelines: 1 timeline
        (1 name), 3 range (1 start, 2 end); 3 the cursor (3 its time (1 time))), 5 views
        (3 name, 6 reports (3 summary)), 7 loading sources (2 status)."""
        state = cls()
        for recording in _field(data, 3):
            for timeline in _field(recording, 2):
                name = _field(_field(timeline, 1)[0], 1)[0].decode()
                ranges = _field(timeline, 3)
                if ranges:
                    start, end = (_field(ranges[0], k) for k in (1, 2))
                    state.timelines[name] = (start[0] if start else 0, end[0] if end else 0)
                else:
                    state.timelines[name] = None
            for cursor in _field(recording, 3):
                times = _field(cursor, 3)
                state.cursor = (_field(times[0], 1) or [0])[0] if times else None
        for view in _field(data, 5):
            name = b"".join(_field(view, 3)).decode()
            state.views[name] = [b"".join(_field(report, 3)).decode()
                                 for report in _field(view, 6)]
        state.loading = [b"".join(_field(source, 2)).decode() for source in _field(data, 7)]
        return state


# ------------------------------------------------------------------ the pixels


def time_panel_row(image: np.ndarray) -> int:
    """The pixel row of the middle of the time panel's header (its play controls): the
    viewer draws grey separator lines across the whole window under its top bar and above
    and below that header; the last two of them bound it."""
    grey = image.mean(axis=2)
    median = np.median(grey, axis=1)
    across = (np.abs(grey - median[:, None]) < 0.02).mean(axis=1)
    lines = np.flatnonzero((across > 0.985) & (median > 0.8) & (median < 0.92))
    if lines.size < 3:
        raise ValueError("no time panel found in the screenshot")
    return int(lines[-2] + lines[-1]) // 2


def regions(image: np.ndarray, panel: int | None = None) -> dict[str, tuple[int, int, int, int]]:
    """The plot areas of the run's blueprint (rig.rerun_recording._blueprint: a left column
    of 3/5 of the width, the 3D view over 3/5 of its height above the three wrist views; the
    metrics over 1/3 of the right column above the drives), as (x0, y0, x1, y1) pixels
    inside each view's title bar and axis labels; and the time panel, whose play button is
    at pixel row ``panel`` (found in ``image`` if not given)."""
    height, width = image.shape[:2]
    panel = time_panel_row(image) if panel is None else panel
    top, bottom = TOP_BAR_PX, panel - 14
    split_x, split_y = round(0.6 * width), top + round(0.6 * (bottom - top))
    column = split_x // 3
    found = {"rig 3D view": (10, top + 30, split_x - 10, split_y - 5)}
    for k, axis in enumerate(("abad", "exfl", "supr")):
        found[f"{axis} plot"] = (k * column + 25, split_y + 30, (k + 1) * column - 5,
                                 bottom - 20)
    found["drives plots"] = (split_x + 10, top + round((bottom - top) / 3) + 55, width - 5,
                             bottom - 20)
    found["time panel"] = (round(0.17 * width), panel + 14, width - 5, height)
    return found


def pixel_checks(image: np.ndarray, boxes: dict[str, tuple[int, int, int, int]]) -> dict:
    """Each region's figure and verdict, from an RGB image (floats 0-1)."""
    results: dict[str, dict] = {}
    for name, (x0, y0, x1, y1) in boxes.items():
        part = image[y0:y1, x0:x1]
        brightest, saturation = part.max(axis=2), part.max(axis=2) - part.min(axis=2)
        if name.startswith("rig"):
            share = float(((brightest < 0.6) & (saturation < 0.1)).mean())  # the legs
            results[name] = {"grey_share": share, "ok": share >= MIN_GREY}
        elif name == "time panel":
            dark = brightest < 0.35
            row = int(np.argmax(dark.mean(axis=1)))  # the data row: the panel's darkest
            columns = np.flatnonzero(dark[row])
            span = float((columns[-1] - columns[0] + 1) / dark.shape[1]) if columns.size else 0.0
            results["time panel data row"] = {"span_share": span, "ok": span >= MIN_SPAN}
        else:
            share = float((saturation > 0.25).mean())  # the series' colours; chrome is grey
            results[name] = {"ink_share": share, "ok": share >= MIN_INK}
    return results


# ------------------------------------------------------------------ serving and browsing


class _FileHandler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")  # the viewer's page is on another port
        super().end_headers()

    def log_message(self, *args: object) -> None:
        pass

    def handle(self) -> None:
        with contextlib.suppress(ConnectionError):  # the browser closed while sending
            super().handle()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class _Memory(threading.Thread):
    """Peak resident memory of the processes whose command line names ``marker``."""

    def __init__(self, marker: str) -> None:
        super().__init__(daemon=True)
        self.marker, self.total, self.largest, self.running = marker, 0, 0, True

    def run(self) -> None:
        while self.running:
            sizes = []
            for process in psutil.process_iter(["cmdline", "memory_info"]):
                try:
                    if self.marker in " ".join(process.info["cmdline"] or ()):
                        sizes.append(process.info["memory_info"].rss)
                except (psutil.Error, TypeError):
                    continue
            self.total = max(self.total, sum(sizes))
            self.largest = max(self.largest, max(sizes, default=0))
            time.sleep(0.5)


def _image(png: Path) -> np.ndarray:
    import matplotlib.image

    return np.asarray(matplotlib.image.imread(str(png)))[..., :3]


def _state(page) -> ViewerState | None:
    raw = page.evaluate("() => window._handle ? Array.from(window._handle.viewer_state()) "
                        ": null")
    return None if raw is None else ViewerState.decode(bytes(raw))


def _point(size: tuple[int, int], at: tuple[float, float]) -> tuple[float, float]:
    return at[0] * size[0], at[1] * size[1]



def console_errors(messages: list[str]) -> list[str]:
    """The browser console's errors, less the requests off this machine that the page
    makes and the script refuses (fonts, an update check, analytics): every uncaught page
    error, and every console error that is not a refused request."""
    return [message for message in messages
            if message.startswith("pageerror")
            or (message.startswith("error") and "ERR_FAILED" not in message
                and "Failed to fetch" not in message)]


def render(path: Path, png: Path, *, timeout_s: float = 3600.0, poll_s: float = 5.0,
           size: tuple[int, int] = SIZE, load_size: tuple[int, int] = LOAD_SIZE, log=print) -> dict:
    """Open ``path`` in the web viewer, wait until it has loaded, screenshot it to ``png``
    and check its pixels; return what was measured."""
    import rerun as rr
    from playwright.sync_api import sync_playwright

    files = http.server.ThreadingHTTPServer(
        ("127.0.0.1", _free_port()),
        functools.partial(_FileHandler, directory=str(path.parent.resolve())))
    threading.Thread(target=files.serve_forever, daemon=True).start()
    viewer_port = _free_port()
    rr.serve_web_viewer(web_port=viewer_port, open_browser=False)
    file_url = f"http://127.0.0.1:{files.server_address[1]}/{path.name}"
    url = f"http://127.0.0.1:{viewer_port}/?renderer=webgl&url={file_url}"
    profile = tempfile.mkdtemp(prefix="rrd-render-profile-")
    memory = _Memory(profile)
    memory.start()
    messages: list[str] = []
    result: dict = {"file": str(path), "size_mb": path.stat().st_size / 1e6, "url": url}
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch_persistent_context(
                profile, executable_path=str(CHROMIUM), headless=True, args=list(FLAGS),
                viewport={"width": load_size[0], "height": load_size[1]})
            page = browser.pages[0] if browser.pages else browser.new_page()
            # no request leaves this machine (fonts, update check, analytics are refused)
            page.route("**/*", lambda route: route.continue_()
                       if route.request.url.startswith("http://127.0.0.1:") else route.abort())
            page.on("console", lambda m: messages.append(f"{m.type}: {m.text.strip()}")
                    if m.type in ("error", "warning") else None)
            page.on("pageerror", lambda error: messages.append(f"pageerror: {error}"))
            start = time.perf_counter()
            transfer: dict[str, float] = {}
            page.on("requestfinished", lambda request: transfer.setdefault(
                "done_s", time.perf_counter() - start) if request.url == file_url else None)
            page.goto(url)
            previous, state = None, ViewerState()
            while True:
                if time.perf_counter() - start > timeout_s:
                    result["loaded"] = False
                    break
                time.sleep(poll_s)
                if page.evaluate("() => !!window._handle && window._handle.has_panicked()"):
                    result["panic"] = page.evaluate("() => window._handle.panic_message()")
                    result["loaded"] = False
                    break
                state = _state(page) or state
                span = state.timelines.get("sim_time")
                log(f"  {time.perf_counter() - start:6.1f} s: sim_time {span} ns, "
                    f"still loading: {state.loading}", flush=True)
                if span and not state.loading and "done_s" in transfer and span == previous:
                    result["loaded"] = True
                    break
                previous = span
            result["load_s"] = time.perf_counter() - start
            result["transfer_s"] = transfer.get("done_s")
            span = state.timelines.get("sim_time")
            result["sim_time_s"] = [t * 1e-9 for t in span] if span else None
            page.set_viewport_size({"width": size[0], "height": size[1]})
            page.mouse.move(size[0] - 2, 2)  # no hover tooltip over the views
            page.screenshot(path=str(png), timeout=600_000)  # a frame at the new size
            time.sleep(poll_s)
            state = _state(page) or state
            result["cursor_s"] = None if state.cursor is None else state.cursor * 1e-9
            result["view_reports"] = {name: reports for name, reports in state.views.items()
                                      if reports}
            shot = time.perf_counter()
            page.screenshot(path=str(png), timeout=600_000)
            result["screenshot_s"] = time.perf_counter() - shot
            browser.close()
    finally:
        memory.running = False
        files.shutdown()
        files.server_close()
        shutil.rmtree(profile, ignore_errors=True)
    result["browser_peak_mb"] = memory.total / 2**20
    result["tab_peak_mb"] = memory.largest / 2**20
    result["console"] = messages
    image = _image(png)
    try:
        boxes = regions(image)
    except ValueError as error:  # no viewer layout at all in the screenshot
        result["pixels"] = {"layout": {"found": 0.0, "ok": False, "error": str(error)}}
        return result
    result["regions"] = boxes
    result["pixels"] = pixel_checks(image, boxes)
    return result


def _report(result: dict) -> bool:
    print(f"{result['file']}: {result['size_mb']:.1f} MB")
    if not result.get("loaded"):
        print(f"  NOT loaded after {result.get('load_s', 0):.0f} s "
              f"{result.get('panic') or ''}".rstrip())
    else:
        first, last = result["sim_time_s"]
        print(f"  loaded in {result['load_s']:.0f} s (file transferred after "
              f"{result['transfer_s']:.0f} s); the viewer's sim_time: {first:.3f}-{last:.3f} s; "
              f"screenshot {result['screenshot_s']:.0f} s")
    print(f"  browser peak resident memory {result['browser_peak_mb']:.0f} MB in all its "
          f"processes, {result['tab_peak_mb']:.0f} MB its largest")
    print(f"  views reporting a problem: {result['view_reports'] or 'none'}")
    errors = console_errors(result["console"])
    print(f"  console: {len(result['console'])} warnings and errors, {len(errors)} of them "
          "errors other than the refused requests off this machine")
    for message in errors[:10]:
        print(f"    {message[:300]}")
    ok = bool(result.get("loaded"))
    for name, check in result["pixels"].items():
        key, value = next((k, v) for k, v in check.items() if k not in ("ok", "error"))
        print(f"  {name}: {key} {100 * value:.2f} % -> {'draws' if check['ok'] else 'EMPTY'}")
        ok &= check["ok"]
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", type=Path)
    parser.add_argument("--png", type=Path, help="the screenshot (one file); default FILE.png")
    parser.add_argument("--json", type=Path, help="write what was measured here")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds to load")
    parser.add_argument("--poll", type=float, default=5.0, help="seconds between looks")
    options = parser.parse_args()
    results, ok = [], True
    for path in options.paths:
        png = options.png or path.with_suffix(".png")
        result = render(path, png, timeout_s=options.timeout, poll_s=options.poll)
        print(f"  screenshot: {png}")
        ok &= _report(result)
        results.append(result)
    if options.json:
        options.json.write_text(json.dumps(results, indent=1))
    if not all(result.get("loaded") for result in results):
        sys.exit(2)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
