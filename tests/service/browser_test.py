"""The dashboard in headless Chromium: it shows live values that change and agree with the API."""
import base64
import json
import os
import shutil
import subprocess
import tempfile
import unittest
import urllib.request

from cdp import DevTools
from harness import Service, data, free_port, wait_until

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
        self.tools = None
        errors = []

        def connected():
            try:
                self.tools = DevTools(debug_port)
            except Exception as e:  # noqa: BLE001 — not up yet
                errors[:] = [e]
            return self.tools is not None

        if not wait_until(connected, 30, every=0.2):
            self.close()
            raise errors[0]
        self.tools.call("Page.enable")

    def open(self, url):
        self.tools.call("Page.navigate", url=url)

    def wait_for(self, script, timeout=30):
        """Evaluates `script` until it gives something truthy; returns it (None on timeout)."""
        value = [None]

        def shown():
            value[0] = self.tools.evaluate(script)
            return bool(value[0])

        return value[0] if wait_until(shown, timeout, every=0.2) else None

    def screenshot(self, name, full_page=False):
        if full_page:  # the whole page, below the window's fold too
            size = self.tools.call("Page.getLayoutMetrics")["cssContentSize"]
            shot = self.tools.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                                   clip={"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1})
        else:
            shot = self.tools.call("Page.captureScreenshot", format="png")
        os.makedirs(ARTIFACTS, exist_ok=True)
        path = os.path.join(ARTIFACTS, name)
        with open(path, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print(f"screenshot: {path}")

    def close(self):
        if self.tools is not None:
            self.tools.close()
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
                  const v = (n) => { const e = document.querySelector('.value[data-name="' + CSS.escape(n) + '"]'); return e ? Number(e.dataset.value) : null; };
                  return {sequence: Number(t.dataset.sequence), X: v('X'), Y: v('Y'), C: v('C'),
                          conn: document.getElementById('conn').textContent,
                          pos: document.getElementById('p-pos').textContent};
                })()"""
            first = browser.wait_for(shown_script)
            self.assertIsNotNone(first, "the dashboard never showed a pose")
            # The next poses are drawn (the stream goes on): a later pose, moved, on the page.
            def moved():
                now = browser.tools.evaluate(shown_script)
                return bool(now) and now["sequence"] > first["sequence"] and \
                    (now["X"], now["C"]) != (first["X"], first["C"])
            wait_until(moved, 10, every=0.2)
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
            # Nor a tool: the default machine has no tools.
            self.assertTrue(browser.tools.evaluate("document.getElementById('p-tool-row').hidden"))
            browser.screenshot("dashboard.png")
        finally:
            browser.close()
            svc.stop()

    def test_plots_and_side_view_draw_on_the_five_axis_machine_and_the_frame_pair_applies(self):
        machine = data("examples/machines/mill-turn-5axis.json")
        svc = Service("--machine", machine, "--replay", data("examples/recordings/mill-turn-5axis-helix.log"),
                      "--rate", "1", "--loop")
        browser = Browser()
        try:
            browser.open(f"http://127.0.0.1:{svc.port}/")
            # Every strip of the plots has drawn its trace: pixels of its colour inside it.
            drawn_script = """(() => {
                  const c = document.getElementById('plots');
                  if (!c.dataset.strips || Number(c.dataset.points) < 200) return null;
                  const g = c.getContext('2d');
                  const rgb = (h) => [1, 3, 5].map((i) => parseInt(h.substr(i, 2), 16));
                  const out = {series: c.dataset.series, points: Number(c.dataset.points), strips: {}};
                  for (const s of JSON.parse(c.dataset.strips)) {
                    const [r, gr, b] = rgb(s.color);
                    const img = g.getImageData(150, s.top, c.width - 160, s.bottom - s.top).data;
                    let n = 0;
                    for (let i = 0; i < img.length; i += 4)
                      if (Math.abs(img[i] - r) < 40 && Math.abs(img[i + 1] - gr) < 40 && Math.abs(img[i + 2] - b) < 40) n++;
                    out.strips[s.name] = n;
                  }
                  const side = document.getElementById('side').getContext('2d').getImageData(0, 0, 640, 640).data;
                  let tool = 0;
                  for (let i = 0; i < side.length; i += 4)
                    if (side[i] > 200 && side[i + 1] > 130 && side[i + 1] < 190 && side[i + 2] < 120) tool++;
                  out.side_tool_pixels = tool;
                  out.ranges = {};
                  for (const s of JSON.parse(c.dataset.strips)) out.ranges[s.name] = [s.lo, s.hi];
                  out.labels = ['view', 'side'].map((id) => JSON.parse(document.getElementById(id).dataset.label || 'null'));
                  const feed = document.getElementById('p-feed').dataset.value;
                  if (!feed) return null;  // the first pose of a loop has no velocity yet
                  out.feed = Number(feed);
                  out.tool = document.getElementById('p-tool').textContent;
                  out.tool_row_hidden = document.getElementById('p-tool-row').hidden;
                  return out;
                })()"""
            drawn = browser.wait_for(drawn_script)
            self.assertIsNotNone(drawn, "the plots never drew")
            self.assertEqual(drawn["series"], "C,X,Y,Z,B,feed")
            for name, pixels in drawn["strips"].items():
                self.assertGreater(pixels, 100, f"strip {name} drew nothing")
            self.assertGreater(drawn["side_tool_pixels"], 50, "the side view shows no tool")
            # The active tool (the 5-axis example's table, tool 1 in the helix recording).
            self.assertFalse(drawn["tool_row_hidden"])
            self.assertEqual(drawn["tool"], "T1 · pocket 1 · offset [0.000, 0.000, 95.500] mm · ⌀ 10.000 mm · "
                                            "10 mm end mill, 3 flutes, HSK-A63")
            self.assertAlmostEqual(drawn["feed"], 7563.7, delta=80)  # the helix's feed
            # Y stands still on the helix (its last digit flickers): drawn over at least 1 mm, not
            # stretched to fill its strip; the feed's range starts at zero, never below.
            y_lo, y_hi = drawn["ranges"]["Y"]
            self.assertGreaterEqual(y_hi - y_lo, 1.0, drawn["ranges"])
            self.assertEqual(drawn["ranges"]["feed"][0], 0, drawn["ranges"])
            # The point's label overlaps no scale or axis label in either view.
            for label in drawn["labels"]:
                self.assertIsNotNone(label)
                self.assertFalse(label["overlaps"], drawn["labels"])
            browser.screenshot("dashboard-5axis.png", full_page=True)
            browser.tools.evaluate("document.querySelector('#windows button[data-s=\"60\"]').click()")
            self.assertEqual(browser.tools.evaluate("document.getElementById('window-s').textContent"), "60")
            # Another frame pair from the URL: the stream and the table follow it.
            browser.open(f"http://127.0.0.1:{svc.port}/?reference=base&tool=b_head")
            shown = browser.wait_for("""(() => {
                  const t = document.getElementById('pose');
                  if (!t.dataset.sequence || document.getElementById('ref').textContent !== 'base') return null;
                  return {sequence: Number(t.dataset.sequence), pos: document.getElementById('p-pos').textContent,
                          tool: document.getElementById('tool').textContent,
                          selected: document.getElementById('ref-frame').value};
                })()""")
            self.assertIsNotNone(shown, "the dashboard did not take the frame pair from its URL")
            self.assertEqual((shown["tool"], shown["selected"]), ("b_head", "base"))
            page = json.load(urllib.request.urlopen(
                f"http://127.0.0.1:{svc.port}/api/v1/poses?reference=base&tool=b_head&from={shown['sequence']}&count=1"))
            pose = page["poses"][0]
            self.assertEqual(shown["pos"], "[" + ", ".join(f"{v:.4f}" for v in pose["position"]) + "]")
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
                  const d = (n) => { const e = document.querySelector('.drive[data-name="' + CSS.escape(n) + '"]');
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

    def test_names_with_quotes_and_markup_are_shown_as_text(self):
        # The odd-names machine: joint names with quotes, `<`, `&`, `|` and blanks, a machine name
        # with markup. The dashboard shows each as written, updates each, and injects nothing.
        machine = data("tests/data/machines/odd-names.json")
        log = os.path.join(tempfile.mkdtemp(prefix="toolpose-odd-"), "sweep.log")
        subprocess.run([os.environ["TOOLPOSE"], "sim", "sweep", "--machine", machine, "--duration", "30",
                        "--rate", "100", "--out", log], check=True)
        svc = Service("--machine", machine, "--replay", log, "--rate", "1")
        browser = Browser()
        try:
            browser.open(f"http://127.0.0.1:{svc.port}/")
            shown = browser.wait_for("""(() => {
                  const names = [...document.querySelectorAll('#axes .axis .name span:first-child')]
                    .map((e) => e.textContent);
                  const values = [...document.querySelectorAll('#axes .value')].map((e) => e.dataset.value);
                  if (names.length < 4 || values.some((v) => v === undefined)) return null;
                  return {names, values: values.map(Number),
                          machine: document.getElementById('machine').textContent,
                          injected: document.querySelectorAll('#axes *:not(div):not(span), body slide, body head').length,
                          options: [...document.querySelectorAll('#ref-frame option')].map((o) => o.textContent)};
                })()""")
            self.assertIsNotNone(shown, "the dashboard never showed the odd names' values")
            self.assertEqual(shown["names"], ["C spindle", "X|slide", "X slide", '2nd "head"'])
            self.assertEqual(shown["machine"], 'Mill <5> & "Turn" \'A\'')
            self.assertEqual(shown["injected"], 0)
            self.assertIn("y<slide>", shown["options"])
            for v in shown["values"]:
                self.assertEqual(v, v)  # a number, not NaN
            # The values move: the sweep drives every joint.
            later = browser.wait_for("""(() => {
                  const v = [...document.querySelectorAll('#axes .value')].map((e) => Number(e.dataset.value));
                  return v.every((x, i) => x !== %s[i]) ? v : null;
                })()""" % json.dumps(shown["values"]))
            self.assertIsNotNone(later, "the odd-named axes never updated")
        finally:
            browser.close()
            svc.stop()

    def test_asks_for_a_token_when_the_api_answers_401_and_keeps_it_for_the_session(self):
        token = "hmi-" + "0123456789abcdef" * 2
        d = tempfile.mkdtemp(prefix="toolpose-tokens-")
        path = os.path.join(d, "tokens")
        with open(path, "w") as f:
            f.write(f"hmi read {token}\n")
        os.chmod(path, 0o600)
        svc = Service("--replay", data("examples/recordings/circle.log"), "--rate", "1", "--loop",
                      "--api-tokens", path, "--read-needs-token")
        browser = Browser()
        try:
            # The browser's prompt answers with the token (and counts how often it was asked).
            browser.tools.call("Page.addScriptToEvaluateOnNewDocument", source=(
                "window.__asked = 0; window.prompt = () => { window.__asked++; return %s; };" % json.dumps(token)))
            browser.open(f"http://127.0.0.1:{svc.port}/")
            shown = browser.wait_for("""(() => {
                  const t = document.getElementById('pose');
                  if (!t || !t.dataset.sequence) return null;
                  return {asked: window.__asked, kept: sessionStorage.getItem('toolpose-token'),
                          options: document.querySelectorAll('#ref-frame option').length};
                })()""")
            self.assertIsNotNone(shown, "the dashboard never showed a pose behind --read-needs-token")
            self.assertEqual(shown["asked"], 1)
            self.assertEqual(shown["kept"], token)
            self.assertGreater(shown["options"], 3)  # /api/v1/machine answered with the token
        finally:
            browser.close()
            svc.stop()
        self.assertNotIn(token, svc.proc_stderr)


if __name__ == "__main__":
    unittest.main()
