"""The dashboard in headless Chromium: it shows live values that change and agree with the API."""
import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import unittest
import urllib.request

from cdp import DevTools
from harness import Service, data

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACTS = os.environ.get("TOOLPOSE_ARTIFACTS", os.path.join(tempfile.gettempdir(), "toolpose-artifacts"))


def free_port():
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Dashboard(unittest.TestCase):
    def test_dashboard_shows_live_values_that_agree_with_the_api(self):
        self.assertTrue(os.path.exists(CHROMIUM), "chromium is not installed (scripts/install-deps installs it)")
        svc = Service("--replay", data("examples/recordings/circle.log"), "--rate", "1", "--loop")
        profile = tempfile.mkdtemp(prefix="toolpose-chromium-")
        debug_port = free_port()
        browser = subprocess.Popen([
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-quic", f"--user-data-dir={profile}", f"--remote-debugging-port={debug_port}",
            "--window-size=1280,900", "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.time() + 30
            tools = None
            while tools is None:
                try:
                    tools = DevTools(debug_port)
                except Exception:  # noqa: BLE001 — not up yet
                    if time.time() > deadline:
                        raise
                    time.sleep(0.2)
            tools.call("Page.enable")
            tools.call("Page.navigate", url=f"http://127.0.0.1:{svc.port}/")

            def shown():
                return tools.evaluate("""(() => {
                  const t = document.getElementById('pose');
                  if (!t || !t.dataset.sequence) return null;
                  const v = (n) => { const e = document.getElementById('val-' + n); return e ? Number(e.dataset.value) : null; };
                  return {sequence: Number(t.dataset.sequence), X: v('X'), Y: v('Y'), C: v('C'),
                          conn: document.getElementById('conn').textContent,
                          pos: document.getElementById('p-pos').textContent};
                })()""")

            first = None
            while time.time() < deadline and not first:
                first = shown()
                time.sleep(0.2)
            self.assertIsNotNone(first, "the dashboard never showed a pose")
            time.sleep(1.0)
            second = shown()
            self.assertGreater(second["sequence"], first["sequence"])
            self.assertNotEqual((second["X"], second["C"]), (first["X"], first["C"]))
            self.assertEqual(second["conn"], "live")
            # The values shown are exactly those of that pose in the API's history.
            seq = second["sequence"]
            page = json.load(urllib.request.urlopen(f"http://127.0.0.1:{svc.port}/api/v1/poses?from={seq}&count=1"))
            pose = page["poses"][0]
            self.assertEqual(pose["sequence"], seq)
            for axis in ("X", "Y", "C"):
                self.assertEqual(second[axis], pose["joints"][axis]["value"], axis)
            self.assertEqual(second["pos"], "[" + ", ".join(f"{v:.4f}" for v in pose["position"]) + "]")
            shot = tools.call("Page.captureScreenshot", format="png")
            os.makedirs(ARTIFACTS, exist_ok=True)
            path = os.path.join(ARTIFACTS, "dashboard.png")
            with open(path, "wb") as f:
                f.write(base64.b64decode(shot["data"]))
            print(f"screenshot: {path}")
        finally:
            browser.terminate()
            try:
                browser.wait(timeout=10)
            except subprocess.TimeoutExpired:
                browser.kill()
            shutil.rmtree(profile, ignore_errors=True)
            svc.stop()


if __name__ == "__main__":
    unittest.main()
