"""The viewer's page in a real browser: headless chromium (WebGL in software) takes a screenshot, which
must show the scene (both AIRs' bases in their colours), not a blank page. `make test` installs
chromium when it is missing; without it this test fails, it does not skip.

Chromium is driven through its DevTools protocol rather than `--screenshot`: that flag shoots when a
virtual-time budget runs out, which with viser's open websocket came too early (an empty panel) or never.
Here the screenshot waits until the panel shows the timeline's status and the page has drawn a few
more frames."""

import base64
import json
import os
import shutil
import subprocess
import time

import matplotlib.image
import numpy as np
from websockets.sync.client import connect

from tests.viewer_files import write_tiny_run

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
WIDTH, HEIGHT = 1280, 800
PANEL_LEFT = 930  # px: the GUI panel (with its blue buttons) lies right of this
NOTICE_BOTTOM = 160  # px: viser's "software WebGL" notice (with an orange bar) lies above this, top left
READY = "makespan of"  # in the timeline's status: the panel has the app's content


class DevTools:
    """The smallest DevTools client: numbered requests on the page's websocket, answers matched by id."""

    def __init__(self, url: str):
        self.socket = connect(url, max_size=2**26)
        self.last_id = 0

    def call(self, method: str, **params):
        self.last_id += 1
        self.socket.send(json.dumps({"id": self.last_id, "method": method, "params": params}))
        while True:
            answer = json.loads(self.socket.recv(timeout=60))
            if answer.get("id") == self.last_id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return answer["result"]


def _page_socket(profile, deadline: float) -> str:
    """The DevTools websocket of chromium's one page (its port is in the profile once it listens)."""
    import urllib.request

    port_file = profile / "DevToolsActivePort"
    while not port_file.exists() or not port_file.read_text().strip():
        assert time.monotonic() < deadline, "chromium did not start its DevTools server"
        time.sleep(0.2)
    port = port_file.read_text().split()[0]
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as answer:
        pages = [t for t in json.load(answer) if t["type"] == "page"]
    return pages[0]["webSocketDebuggerUrl"]


SHADED = 2000  # colours in a rendered scene (shading); a blank page or a bare panel has a few dozen
AIR_PIXELS = 500  # pixels of an AIR's colour once its base and head are drawn


def scene_of(path) -> np.ndarray:
    """The screenshot's scene, below the notice and left of the panel: (H, W, 3) ints 0..255."""
    rgb = (matplotlib.image.imread(path)[..., :3] * 255).astype(int)
    assert rgb.shape == (HEIGHT, WIDTH, 3)
    return rgb[NOTICE_BOTTOM:, :PANEL_LEFT]


def scene_colours(path) -> int:
    return len(np.unique(scene_of(path).reshape(-1, 3), axis=0))


def screenshot(url: str, path, profile, drawn, timeout: float = 120.0) -> str:
    """Open `url` in headless chromium, wait for the viewer's panel, then save a PNG every second until
    `drawn(path)` is true or `timeout` s have passed; returns the page's text."""
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",  # WebGL in software (three.js needs it; no GPU here)
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--remote-debugging-port=0",
        url,
    ]
    deadline = time.monotonic() + timeout
    browser = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        page = DevTools(_page_socket(profile, deadline))
        # --window-size counts the browser's own bars: fix the page's size itself.
        page.call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT, deviceScaleFactor=1, mobile=False)
        text = ""
        while READY not in text:
            assert time.monotonic() < deadline, f"the panel never showed {READY!r}; the page read: {text[:300]!r}"
            time.sleep(0.5)
            text = page.call("Runtime.evaluate", expression="document.body.innerText")["result"].get("value", "")
        # The scene's messages came before the panel's last; the renderer (WebGL in software) draws
        # the meshes over several frames, seconds apart when the machine is busy (the part shaded
        # before the AIRs): shoot until the whole scene is drawn or the deadline passes.
        while True:
            page.call("Runtime.evaluate", expression="new Promise(r => setTimeout(r, 1000))", awaitPromise=True)
            path.write_bytes(base64.b64decode(page.call("Page.captureScreenshot", format="png")["data"]))
            if drawn(path) or time.monotonic() > deadline:
                break
        page.socket.close()
        return text
    finally:
        browser.terminate()
        browser.wait(timeout=30)


def air_pixels(path) -> tuple[int, int]:
    """Pixels of the scene in air1's colour (tab:blue, shaded) and in air2's (tab:orange)."""
    scene = scene_of(path)
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    blue = (b > 120) & (b > r + 60) & (b > g + 20)
    orange = (r > 180) & (r > g + 60) & (g > b + 40)
    return int(blue.sum()), int(orange.sum())


def whole_scene(path) -> bool:
    return scene_colours(path) > SHADED and min(air_pixels(path)) > AIR_PIXELS


def test_page_shows_the_scene(tmp_path, dome_part):
    assert os.path.exists(CHROMIUM), f"{CHROMIUM} is missing: `make test` installs it (apt-get install -y chromium)"
    from fpjax.viewer.app import ViewerApp
    from fpjax.viewer.inputs import load_inputs

    viewer = ViewerApp(load_inputs(*map(str, write_tiny_run(tmp_path, dome_part[0]))), port=0)
    try:
        viewer.set_time(30.0)
        shot = tmp_path / "viewer.png"
        text = screenshot(viewer.url, shot, tmp_path / "profile", whole_scene)
    finally:
        viewer.stop()
    assert "t = 30.0 s of 960.3 s (makespan of #1)" in text
    assert scene_colours(shot) > SHADED
    blue, orange = air_pixels(shot)  # each AIR's base and head
    assert blue > AIR_PIXELS and orange > AIR_PIXELS, (blue, orange)
