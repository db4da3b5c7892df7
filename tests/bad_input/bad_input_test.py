"""The bad-input catalogue (tests/data/bad/cases.json): each case asserts the exact user-facing
error and that nothing valid was lost — counts add up, the good lines around a bad one are still
used, the service keeps serving."""
import json
import os
import re
import subprocess
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "service"))
from harness import SOURCE_DIR, TOOLPOSE, Service, data, raw_request  # noqa: E402

BAD = os.path.join(SOURCE_DIR, "tests", "data", "bad")
CASES = json.load(open(os.path.join(BAD, "cases.json")))


def run(*args):
    return subprocess.run([TOOLPOSE, *args], capture_output=True, text=True, timeout=30)


class Catalogue(unittest.TestCase):
    def test_there_are_enough_cases(self):
        self.assertGreaterEqual(len(CASES), 50)
        self.assertEqual({c["kind"] for c in CASES}, {"candump", "dbc", "machine", "canopen", "urdf", "tools", "cli", "toolposed", "http"})

    def test_candump_logs(self):
        for c in (c for c in CASES if c["kind"] == "candump"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                r = run("replay", path, "--format", "summary")
                if "refused" in c:  # the whole input is bad: exit 1, nothing on stdout
                    self.assertEqual(r.returncode, 1, r.stderr)
                    self.assertEqual(r.stderr, f"{path}:{c['line']}: {c['reason']}\n{path}: {c['refused']}\n")
                    self.assertEqual(r.stdout, "")
                    continue
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertEqual(r.stderr, f"{path}:{c['line']}: {c['reason']}\n")
                s = json.loads(r.stdout)
                for k, v in c["summary"].items():
                    self.assertEqual(s[k], v, k)
                self.assertEqual(s["lines"], s["frames"] + s["skipped_lines"] + s["malformed_lines"])
                self.assertEqual(s["frames"], s["decoded_frames"] + s["unmapped_frames"] + s["decode_errors"])
                self.assertEqual(s["last_pose"]["joints"]["X"]["value"], 40.0016)  # the line after it counts
                strict = run("replay", path, "--strict")
                self.assertEqual(strict.returncode, 1)
                self.assertEqual(strict.stderr, f"{path}:{c['line']}: {c['reason']}\n")
                self.assertEqual(len(strict.stdout.splitlines()), 1)  # poses before the bad line came out

    def test_dbc_files(self):
        for c in (c for c in CASES if c["kind"] == "dbc"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                r = run("decode", "/dev/null", "--dbc", path)
                self.assertEqual(r.returncode, 1)
                self.assertEqual(r.stderr, f"toolpose: {path}:{c['reason']}\n")
                self.assertEqual(r.stdout, "")

    def test_machine_files(self):
        for c in (c for c in CASES if c["kind"] == "machine"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                if c.get("command") == "replay":  # refused once the DBC is read: its axes
                    r = run("replay", os.devnull, "--machine", path)
                else:
                    r = run("fk", "--machine", path, "X=1", "Y=1", "C=1")
                self.assertEqual(r.returncode, 1)
                sep = ":" if c.get("located") else ": "
                self.assertEqual(r.stderr, f"toolpose: {path}{sep}{c['reason']}\n")
                self.assertEqual(r.stdout, "")

    def test_canopen_machines(self):
        # The reason starts with the file at fault, relative to tests/data/bad/canopen: the machine
        # file, or the EDS/DCF file it names.
        for c in (c for c in CASES if c["kind"] == "canopen"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                r = run("replay", os.devnull, "--machine", path)
                self.assertEqual(r.returncode, 1)
                self.assertEqual(r.stderr, f"toolpose: {os.path.join(BAD, 'canopen')}/{c['reason']}\n")
                self.assertEqual(r.stdout, "")

    def test_urdf_files(self):
        # The reason starts with the file at fault, relative to tests/data/bad/urdf: the URDF, or
        # the machine file that names one; urdfdom's own messages name the element.
        for c in (c for c in CASES if c["kind"] == "urdf"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                r = run("fk", "--machine", path, "X=1")
                self.assertEqual(r.returncode, 1)
                self.assertEqual(r.stderr, f"toolpose: {os.path.join(BAD, 'urdf')}/{c['reason']}\n")
                self.assertEqual(r.stdout, "")

    def test_tool_tables(self):
        # docs/interface.md, "Tools": the reason starts with the file at fault, relative to
        # tests/data/bad/tools: the table (FILE:LINE:COLUMN) or the machine file that names it.
        where = os.path.join(BAD, "tools")
        for c in (c for c in CASES if c["kind"] == "tools"):
            with self.subTest(c["name"]):
                path = os.path.join(BAD, c["file"])
                r = run("fk", "--machine", path, "X=1", "Y=1", "C=1")
                self.assertEqual(r.returncode, 1)
                self.assertEqual(r.stderr, f"toolpose: {where}/{c['reason'].format(dir=where)}\n")
                self.assertEqual(r.stdout, "")

    def test_command_lines(self):
        for c in (c for c in CASES if c["kind"] == "cli"):
            with self.subTest(c["name"]):
                r = run(*c["args"])
                self.assertEqual(r.returncode, c["exit"], r.stderr)
                self.assertIn(c["stderr"], r.stderr.splitlines()[0] if c["stderr"].startswith("toolpose:") else r.stderr)
                if c["stderr"].startswith("toolpose:"):
                    self.assertEqual(r.stderr.splitlines()[0], c["stderr"])
                self.assertEqual(r.stdout, "")


    def test_service_command_lines(self):
        # toolposed refuses a bad flag before it listens: nothing on stdout, the reason first.
        for c in (c for c in CASES if c["kind"] == "toolposed"):
            with self.subTest(c["name"]):
                r = subprocess.run([os.environ["TOOLPOSED"], "--listen", "127.0.0.1:0", *c["args"]],
                                   capture_output=True, text=True, timeout=30)
                self.assertEqual(r.returncode, c["exit"], r.stderr)
                self.assertTrue(r.stderr.splitlines()[0].startswith(c["stderr"]), r.stderr)
                self.assertEqual(r.stdout, "")


class HttpRequests(unittest.TestCase):
    def test_bad_requests_get_their_status_and_the_service_keeps_serving(self):
        svc = Service("--replay", data("tests/data/xyc-example.log"), "--rate", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[0] == 200))
            status, good = svc.json("/api/v1/pose")
            for c in (c for c in CASES if c["kind"] == "http"):
                with self.subTest(c["name"]):
                    raw = open(os.path.join(BAD, c["file"]), "rb").read()
                    out = raw_request(svc.port, raw, one_response=True)
                    m = re.match(rb"HTTP/1\.1 (\d{3}) ", out)
                    self.assertIsNotNone(m, out[:100])
                    self.assertEqual(int(m.group(1)), c["status"])
                    body = json.loads(out.split(b"\r\n\r\n", 1)[1])
                    self.assertEqual(body["error"]["code"], c["code"])
                    self.assertTrue(body["error"]["message"])
                    status, pose = svc.json("/api/v1/pose")
                    self.assertEqual((status, pose), (200, good))
        finally:
            self.assertEqual(svc.stop(), 0)


if __name__ == "__main__":
    unittest.main()
