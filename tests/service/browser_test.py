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
from harness import Service, data, free_port

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACTS = os.environ.get("TOOLPOSE_ARTIFACTS", os.path.join(tempfile.gettempdir(), "toolpose-artifacts"))




class Browser:
    """Headless Chromium driven over the DevTools protocol, on one page."""

    def __init__(self):
        self.profile = tempfile.mkdtemp(prefix="toolpose-chromium-")
        debug_port = free_port()
        self.process = subprocess.Popen([
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-quic", f"--user-data-dir={self.profile}", f"--remote-debugging-port={debug_port}",
            "--window-size=1280,900", "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 30
        self.tools = None
        while self.tools is None:
            try:
                self.tools = DevTools(debug_port)
            except Exception:  # noqa: BLE001 — not up yet
                if time.time() > deadline:
                    self.close()
                    raise
                time.sleep(0.2)
        self.tools.call("Page.enable")

    def open(self, url):
        self.tools.call("Page.navigate", url=url)

    def wait_for(self, script, timeout=30):
        """Evaluates `script` until it gives something truthy; returns it (None on timeout)."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            value = self.tools.evaluate(script)
            if value:
                return value
            time.sleep(0.2)
        return None

    def screenshot(self, name):
        shot = self.tools.call("Page.captureScreenshot", format="png")
        os.makedirs(ARTIFACTS, exist_ok=True)
        path = os.path.join(ARTIFACTS, name)
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print(f"screenshot: {path}")

    def close(self):
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


class Dashboard(unittest.TestCase):
    def setUp(self):
        self.assertTrue(os.path.exists(CHROMIUM), "chromium is not installed (scripts/install-deps installs it)")

    def test_dashboard_shows_live_values_that_agree_with_the_api(self):
        svc = Service("--replay", data("examples/recordings/circle.log"), "--rate", "1", "--loop")
        browser = Browser()
        try:
            browser.open(f"http://127.0.0.1:{svc.port}/")
            shown_script = """(() => {
                  const t = document.getElementById('pose');
                  if (!t || !t.dataset.sequence) return null;
                  const v = (n) => { const e = document.getElementById('val-' + n); return e ? Number(e.dataset.value) : null; };
                  return {sequence: Number(t.dataset.sequence), X: v('X'), Y: v('Y'), C: v('C'),
                          conn: document.getElementById('conn').textContent,
                          pos: document.getElementById('p-pos').textContent};
                })()"""
            first = browser.wait_for(shown_script)
            self.assertIsNotNone(first, "the dashboard never showed a pose")
            time.sleep(1.0)
            second = browser.tools.evaluate(shown_script)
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
            # A machine without CANopen drives shows no drive line.
            self.assertFalse(browser.tools.evaluate("document.querySelectorAll('.drive').length"))
            browser.screenshot("dashboard.png")
        finally:
            browser.close()
            svc.stop()

    def test_dashboard_shows_each_drives_state(self):
        # The CANopen example with the Y drive faulting one second in.
        log = os.path.join(tempfile.mkdtemp(prefix="toolpose-canopen-"), "fault.log")
        machine = data("examples/machines/mill-turn-canopen.json")
        subprocess.run([os.environ["TOOLPOSE"], "sim", "circle", "--machine", machine, "--duration", "30",
                        "--rate", "100", "--fault", "Y@1", "--out", log], check=True)
        svc = Service("--machine", machine, "--replay", log, "--rate", "1")
        browser = Browser()
        try:
            browser.open(f"http://127.0.0.1:{svc.port}/")
            drives = browser.wait_for("""(() => {
                  const d = (n) => { const e = document.getElementById('drv-' + n);
                                     return e ? {text: e.textContent, cls: e.className, emcy: e.dataset.emcy} : null; };
                  const y = d('Y');
                  return y && y.emcy ? {X: d('X'), Y: y, C: d('C')} : null;
                })()""")
            self.assertIsNotNone(drives, "the dashboard never showed the Y drive's emergency")
            self.assertEqual(drives["Y"]["text"], "node 2 · operational · fault · EMCY 0x7305")
            self.assertEqual(drives["Y"]["cls"], "drive stale")
            self.assertEqual(drives["X"]["text"], "node 1 · operational · operation enabled")
            self.assertEqual(drives["X"]["cls"], "drive fresh")
            self.assertTrue(drives["C"]["text"].startswith("node 3 · operational"))
            browser.screenshot("dashboard-canopen.png")
        finally:
            browser.close()
            svc.stop()


if __name__ == "__main__":
    unittest.main()
