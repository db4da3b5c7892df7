"""Tokens, roles and the first writes (docs/interface.md, "Tokens" and "Writes"), against a real
toolposed: read-only without a token file, every token and role case, the tool table written back
to its file and used by the poses from then on."""
import json
import os
import shutil
import stat
import tempfile
import time
import unittest

from harness import SOURCE_DIR, Service, data

READ = "hmi-0123456789abcdef"
WRITE = "setter-fedcba9876543210"
CIRCLE = data("examples/recordings/circle.log")
RECORDING = data("examples/recordings/mill-turn-5axis-tool-change.log")


def request(svc, method, path, body=None, token=None, content_type="application/json"):
    headers = {}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    if body is not None:
        headers["Content-Type"] = content_type
    c = svc.conn()
    c.request(method, path, body=None if body is None else (body if isinstance(body, bytes) else json.dumps(body)),
              headers=headers)
    r = c.getresponse()
    text = r.read()
    c.close()
    return r, (json.loads(text) if text and r.getheader("Content-Type", "").startswith("application/json") else text)


class Setup:
    """A copy of the 5-axis example in a temp folder (its table is written to), a token file."""

    def __init__(self, active=True):
        self.dir = tempfile.mkdtemp(prefix="toolpose-writes-")
        for f in ("mill-turn-5axis.json", "mill-turn-5axis.dbc", "mill-turn-5axis.tbl"):
            shutil.copy(data("examples/machines/" + f), self.dir)
        self.machine = os.path.join(self.dir, "mill-turn-5axis.json")
        self.table = os.path.join(self.dir, "mill-turn-5axis.tbl")
        if not active:
            with open(self.machine) as f:
                m = json.load(f)
            del m["tools"]["active"]
            with open(self.machine, "w") as f:
                json.dump(m, f)
        self.tokens = os.path.join(self.dir, "tokens")
        with open(self.tokens, "w") as f:
            f.write(f"# name role token\nhmi read {READ}\nsetter write {WRITE}\n")
        os.chmod(self.tokens, 0o600)

    def close(self):
        shutil.rmtree(self.dir)


class Tokens(unittest.TestCase):
    def test_without_a_token_file_every_write_is_forbidden(self):
        s = Setup()
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "0")
        try:
            r, body = request(svc, "PUT", "/api/v1/tools/3", {"offset": [0, 0, 1]})
            self.assertEqual(r.status, 403)
            self.assertEqual(body["error"], {"code": "forbidden", "message": "read-only: writes need --api-tokens"})
            r, body = request(svc, "GET", "/api/v1/tools")
            self.assertEqual(r.status, 200)  # reads are open
        finally:
            svc.stop()
            s.close()

    def test_a_token_file_others_can_read_is_refused(self):
        s = Setup()
        os.chmod(s.tokens, 0o640)
        with self.assertRaises(RuntimeError) as e:
            Service("--machine", s.machine, "--replay", RECORDING, "--api-tokens", s.tokens)
        self.assertIn(f"mode 0640 lets the group read or write it: chmod 600 {s.tokens}", str(e.exception))
        s.close()

    def test_every_token_and_role_case(self):
        s = Setup()
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "0", "--api-tokens", s.tokens)
        try:
            r, body = request(svc, "PUT", "/api/v1/tools/3", {"offset": [0, 0, 1]})
            self.assertEqual((r.status, body["error"]["code"]), (401, "unauthorized"))
            self.assertEqual(r.getheader("WWW-Authenticate"), 'Bearer realm="toolposed"')
            r, body = request(svc, "PUT", "/api/v1/tools/3", {"offset": [0, 0, 1]}, token="x" * 20)
            self.assertEqual((r.status, body["error"]["code"]), (401, "unauthorized"))
            r, body = request(svc, "PUT", "/api/v1/tools/3", {"offset": [0, 0, 1]}, token=READ)
            self.assertEqual((r.status, body["error"]["code"]), (403, "forbidden"))
            r, body = request(svc, "PUT", "/api/v1/tools/3", {"offset": [0, 0, 1]}, token=WRITE)
            self.assertEqual(r.status, 200, body)
            # Reads stay open without --read-needs-token (200 once the first pose is formed).
            self.assertTrue(svc.wait_for(lambda: request(svc, "GET", "/api/v1/pose")[0].status == 200))
            r, text = svc.get("/metrics")
            m = {l.split()[0]: l.split()[1] for l in text.decode().splitlines() if l.startswith("toolpose_http_")}
            self.assertEqual(m['toolpose_http_auth_failures_total{reason="missing"}'], "1")
            self.assertEqual(m['toolpose_http_auth_failures_total{reason="unknown"}'], "1")
            self.assertEqual(m['toolpose_http_auth_failures_total{reason="read_only_token"}'], "1")
            self.assertEqual(m['toolpose_http_writes_total{endpoint="/api/v1/tools/N"}'], "1")
        finally:
            svc.stop()
            s.close()
        self.assertIn("tools: setter replaced tool 3", svc.proc_stderr)
        for secret in (READ, WRITE):  # tokens are never logged
            self.assertNotIn(secret, svc.proc_stderr)

    def test_read_needs_token_everywhere_but_healthz_and_the_stream_takes_access_token(self):
        s = Setup()
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "1", "--loop",
                      "--api-tokens", s.tokens, "--read-needs-token")
        try:
            self.assertEqual(request(svc, "GET", "/api/v1/tools")[0].status, 401)
            self.assertEqual(request(svc, "GET", "/")[0].status, 200)  # the page holds no data
            # /healthz needs no token. It is 503 (source "missing") until the replay has opened
            # its file, so it is awaited: without a token it would stay 401.
            self.assertTrue(svc.wait_for(lambda: request(svc, "GET", "/healthz")[0].status == 200))
            self.assertEqual(request(svc, "GET", "/api/v1/tools", token=READ)[0].status, 200)
            c = svc.conn()
            c.request("GET", f"/api/v1/stream?access_token={READ}&max_rate_hz=10")
            r = c.getresponse()
            self.assertEqual(r.status, 200)
            self.assertEqual(r.getheader("Content-Type"), "text/event-stream")
            self.assertIn(b"event: pose", r.fp.readline() + r.fp.readline() + r.fp.readline())
            c.close()
            c = svc.conn()
            c.request("GET", "/api/v1/stream?access_token=nope-nope-nope-nope")
            self.assertEqual(c.getresponse().status, 401)
            c.close()
        finally:
            svc.stop()
            s.close()
        self.assertNotIn(READ, svc.proc_stderr)


class Writes(unittest.TestCase):
    def test_the_table_is_written_back_and_poses_use_it_from_then_on(self):
        s = Setup(active=False)  # the tool is set over HTTP
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "1", "--loop",
                      "--api-tokens", s.tokens)
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[0] == 200))
            r, body = request(svc, "PUT", "/api/v1/tool", {"number": 12}, token=WRITE)
            self.assertEqual(r.status, 200, body)
            self.assertEqual(body["number"], 12)
            self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[1]["tool"]["number"] == 12))
            z_before = svc.json("/api/v1/pose")[1]["tool"]["offset"][2]
            self.assertEqual(z_before, 101.4)
            r, body = request(svc, "PUT", "/api/v1/tools/12",
                              {"offset": [0, 0, 77.5], "pocket": 4, "diameter": 3, "comment": "reground"},
                              token=WRITE)
            self.assertEqual(r.status, 200, body)
            self.assertEqual(body, {"number": 12, "pocket": 4, "offset": [0.0, 0.0, 77.5], "diameter": 3.0,
                                    "comment": "reground"})
            with open(s.table) as f:
                text = f.read()
            self.assertIn("T12 P4 X+0.000000 Y+0.000000 Z+77.500000 D+3.000000 I+0.000000 J+0.000000 Q0 ;reground\n", text)
            self.assertFalse(os.path.exists(s.table + ".toolpose-new"))
            self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[1]["tool"]["offset"] == [0.0, 0.0, 77.5]))
            # The tip moved with the new length: the pose and the tool of one answer agree.
            pose = svc.json("/api/v1/pose")[1]
            self.assertEqual(pose["tool"]["comment"], "reground")
            r, body = request(svc, "DELETE", "/api/v1/tools/3", token=WRITE)
            self.assertEqual((r.status, body["number"]), (200, 3))
            with open(s.table) as f:
                self.assertNotIn("T3 ", f.read())
            self.assertEqual([t["number"] for t in svc.json("/api/v1/tools")[1]["tools"]], [1, 2, 7, 12])
            self.assertEqual(len(svc.json("/api/v1/machine")[1]["tools"]["table"]), 4)
            r, body = request(svc, "DELETE", "/api/v1/tools/3", token=WRITE)
            self.assertEqual((r.status, body["error"]["code"]), (404, "not_found"))
        finally:
            self.assertEqual(svc.stop(), 0)
        # A restart reads the table as written.
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "0")
        try:
            tools = svc.json("/api/v1/tools")[1]["tools"]
            self.assertEqual(tools[-1], {"number": 12, "pocket": 4, "offset": [0.0, 0.0, 77.5], "diameter": 3.0,
                                         "comment": "reground"})
        finally:
            svc.stop()
            s.close()

    def test_bad_bodies_and_conflicts_are_refused_naming_the_field(self):
        s = Setup()  # the tool comes from a signal
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "0", "--api-tokens", s.tokens)
        try:
            cases = [
                ("PUT", "/api/v1/tool", {"number": 2}, 409, "conflict"),
                ("PUT", "/api/v1/tools/5", {"offset": [0, 0]}, 400, "bad_request"),
                ("PUT", "/api/v1/tools/5", {"offset": [0, 0, 1], "length": 3}, 400, "bad_request"),
                ("PUT", "/api/v1/tools/5", {"pocket": 2}, 400, "bad_request"),
                ("PUT", "/api/v1/tools/5", {"offset": [0, 0, 1], "comment": "a;b"}, 400, "bad_request"),
                ("PUT", "/api/v1/tools/0", {"offset": [0, 0, 1]}, 400, "bad_request"),
                ("PUT", "/api/v1/tools/5", b"{not json", 400, "bad_request"),
                # Found by fuzz_http: a number JSON cannot hold (it once escaped as an exception).
                ("PUT", "/api/v1/tools/5", b'{"offset": [1, 0, 12.5], "x": [6666666e6666666666]}', 400,
                 "bad_request"),
                ("PUT", "/api/v1/tools/5", b" " * 70000, 413, "payload_too_large"),
                ("POST", "/api/v1/tools/5", {"offset": [0, 0, 1]}, 405, "method_not_allowed"),
                ("GET", "/api/v1/tool", None, 405, "method_not_allowed"),
            ]
            for method, path, body, status, code in cases:
                with self.subTest(f"{method} {path} {body!r:.40}"):
                    r, answer = request(svc, method, path, body, token=WRITE)
                    self.assertEqual((r.status, answer["error"]["code"]), (status, code), answer)
            r, answer = request(svc, "PUT", "/api/v1/tools/5", b"{}", token=WRITE, content_type="text/plain")
            self.assertEqual((r.status, answer["error"]["code"]), (415, "unsupported_media_type"))
            r, answer = request(svc, "PUT", "/api/v1/tools/5", {"offset": [0, 0, 1]}, token=WRITE)
            self.assertEqual(r.status, 200)
            r, answer = request(svc, "GET", "/api/v1/pose", b"x")  # GET keeps a body limit of 0
            self.assertEqual((r.status, answer["error"]["code"]), (400, "bad_request"))
        finally:
            svc.stop()
            s.close()

    def test_a_client_that_expects_100_continue_gets_it_before_sending_the_body(self):
        import socket
        s = Setup()
        svc = Service("--machine", s.machine, "--replay", RECORDING, "--rate", "0", "--api-tokens", s.tokens)
        try:
            body = json.dumps({"offset": [0, 0, 5], "comment": "x" * 3000}).encode()
            c = socket.create_connection(("127.0.0.1", svc.port), timeout=5)
            c.sendall(b"PUT /api/v1/tools/40 HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      b"Authorization: Bearer " + WRITE.encode() + b"\r\nExpect: 100-continue\r\n"
                      b"Content-Length: " + str(len(body)).encode() + b"\r\nConnection: close\r\n\r\n")
            self.assertEqual(c.recv(25), b"HTTP/1.1 100 Continue\r\n\r\n")
            c.sendall(body)
            out = b""
            while True:
                chunk = c.recv(65536)
                if not chunk:
                    break
                out += chunk
            c.close()
            self.assertTrue(out.startswith(b"HTTP/1.1 200 "), out[:100])
        finally:
            svc.stop()
            s.close()

    def test_writes_on_a_machine_without_tools_are_not_found(self):
        d = tempfile.mkdtemp()
        tokens = os.path.join(d, "tokens")
        with open(tokens, "w") as f:
            f.write(f"setter write {WRITE}\n")
        os.chmod(tokens, 0o600)
        svc = Service("--replay", CIRCLE, "--rate", "0", "--api-tokens", tokens)
        try:
            r, body = request(svc, "PUT", "/api/v1/tools/5", {"offset": [0, 0, 1]}, token=WRITE)
            self.assertEqual((r.status, body["error"]["code"]), (404, "not_found"))
        finally:
            svc.stop()
            shutil.rmtree(d)


if __name__ == "__main__":
    unittest.main()


class Cors(unittest.TestCase):
    """docs/interface.md, "CORS": off by default (OPTIONS 405); with --cors-origin, a matching
    Origin gets Access-Control-Allow-Origin and OPTIONS preflights are answered."""

    def test_off_by_default(self):
        svc = Service("--replay", CIRCLE, "--rate", "0")
        try:
            r, _ = request(svc, "OPTIONS", "/api/v1/pose")
            self.assertEqual(r.status, 405)
            c = svc.conn()
            c.request("GET", "/healthz", headers={"Origin": "https://hmi.plant.example"})
            r = c.getresponse()
            r.read()
            c.close()
            self.assertIsNone(r.getheader("Access-Control-Allow-Origin"))
        finally:
            svc.stop()

    def test_matching_origins_and_preflights(self):
        svc = Service("--replay", CIRCLE, "--rate", "0", "--cors-origin", "https://hmi.plant.example",
                      "--cors-origin", "https://mes.plant.example")
        try:
            def get(path, origin, method="GET", extra=None):
                c = svc.conn()
                c.request(method, path, headers={"Origin": origin, **(extra or {})})
                r = c.getresponse()
                r.read()
                c.close()
                return r
            r = get("/api/v1/tools/3", "https://mes.plant.example", "OPTIONS",
                    {"Access-Control-Request-Method": "PUT"})
            self.assertEqual(r.status, 204)
            self.assertEqual(r.getheader("Access-Control-Allow-Origin"), "https://mes.plant.example")
            self.assertEqual(r.getheader("Access-Control-Allow-Methods"), "PUT, DELETE")
            self.assertEqual(r.getheader("Access-Control-Allow-Headers"), "Authorization, Content-Type")
            self.assertEqual(r.getheader("Access-Control-Max-Age"), "600")
            r = get("/api/v1/pose", "https://hmi.plant.example", "OPTIONS")
            self.assertEqual(r.getheader("Access-Control-Allow-Methods"), "GET, HEAD")
            r = get("/healthz", "https://hmi.plant.example")
            self.assertEqual(r.getheader("Access-Control-Allow-Origin"), "https://hmi.plant.example")
            self.assertEqual(r.getheader("Vary"), "Origin")
            r = get("/healthz", "https://evil.example")
            self.assertIsNone(r.getheader("Access-Control-Allow-Origin"))
            self.assertEqual(get("/nowhere", "https://hmi.plant.example", "OPTIONS").status, 404)
        finally:
            svc.stop()
        svc = Service("--replay", CIRCLE, "--rate", "0", "--cors-origin", "*")
        try:
            c = svc.conn()
            c.request("GET", "/healthz", headers={"Origin": "https://anything.example"})
            r = c.getresponse()
            r.read()
            c.close()
            self.assertEqual(r.getheader("Access-Control-Allow-Origin"), "*")
        finally:
            svc.stop()
