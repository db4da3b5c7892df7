"""HTTP tests against a real toolposed (the README's toolposed and HTTP API sections)."""
import json
import re
import os
import signal
import socket
import threading
import time
import unittest

from harness import SOURCE_DIR, Service, data, raw_request, replay_jsonl, unsent_bytes, wait_until

CIRCLE = data("examples/recordings/circle.log")
EXAMPLE = data("tests/data/xyc-example.log")


def finished(svc):
    status, h = svc.json("/healthz")
    return h["source"]["state"] == "finished"


class ReplayedValues(unittest.TestCase):
    """The service's poses equal `toolpose replay` of the same recording, sequence by sequence."""

    @classmethod
    def setUpClass(cls):
        cls.svc = Service("--replay", CIRCLE, "--rate", "0")
        assert cls.svc.wait_for(lambda: finished(cls.svc)), "replay did not finish"
        cls.expected = replay_jsonl(CIRCLE)

    @classmethod
    def tearDownClass(cls):
        cls.svc.stop()

    def test_pose_is_the_last_replayed_pose(self):
        status, pose = self.svc.json("/api/v1/pose")
        self.assertEqual(status, 200)
        self.assertEqual(pose, self.expected[-1])

    def test_history_holds_the_same_sequence_of_poses(self):
        got = []
        start = 1
        while True:
            status, page = self.svc.json(f"/api/v1/poses?from={start}&count=500")
            self.assertEqual(status, 200)
            self.assertEqual(page["first_sequence"], 1)
            self.assertEqual(page["last_sequence"], len(self.expected))
            self.assertEqual(page["next_sequence"], len(self.expected) + 1)
            got += page["poses"]
            if not page["poses"]:
                break
            start = page["poses"][-1]["sequence"] + 1
        self.assertEqual(len(got), len(self.expected))
        self.assertEqual(got, self.expected)

    def test_history_paging_rules(self):
        status, page = self.svc.json("/api/v1/poses")
        self.assertEqual(len(page["poses"]), 100)  # default count
        self.assertEqual(page["poses"][0]["sequence"], 1)  # from defaults to first_sequence
        status, page = self.svc.json(f"/api/v1/poses?from={len(self.expected) + 1}")
        self.assertEqual(status, 200)
        self.assertEqual(page["poses"], [])  # from = next_sequence: nothing new yet
        for bad in ["from=0", f"from={len(self.expected) + 2}"]:
            status, body = self.svc.json("/api/v1/poses?" + bad)
            self.assertEqual(status, 400, bad)
            self.assertEqual(body["error"]["code"], "out_of_range", bad)
        for bad in ["count=10001", "count=abc", "from=-1", "count=1e3"]:
            status, body = self.svc.json("/api/v1/poses?" + bad)
            self.assertEqual(status, 400, bad)
            self.assertEqual(body["error"]["code"], "bad_request", bad)
        status, page = self.svc.json("/api/v1/poses?count=10000")
        self.assertEqual(len(page["poses"]), len(self.expected))

    def test_last_gives_the_newest_poses(self):
        status, page = self.svc.json("/api/v1/poses?last=3")
        self.assertEqual(status, 200)
        self.assertEqual([p["sequence"] for p in page["poses"]], [len(self.expected) - 2, len(self.expected) - 1, len(self.expected)])
        self.assertEqual(page["poses"], self.expected[-3:])
        status, body = self.svc.json("/api/v1/poses?last=3&from=1")
        self.assertEqual((status, body["error"]["message"]), (400, "last goes without from and count"))

    def test_unknown_and_repeated_query_parameters_are_bad_requests(self):
        cases = {
            "/api/v1/poses?frm=3": "unknown query parameter 'frm' (/api/v1/poses takes reference, tool, from, count, last)",
            "/api/v1/pose?count=3": "unknown query parameter 'count' (/api/v1/pose takes reference, tool)",
            "/api/v1/poses?from=1&from=2": "query parameter 'from' is given twice",
            "/api/v1/stream?max_rate_hz=1&max_rate_hz=2": "query parameter 'max_rate_hz' is given twice",
            "/api/v1/stream?rate=5": "unknown query parameter 'rate' (/api/v1/stream takes reference, tool, from, max_rate_hz, access_token)",
            "/healthz?verbose": "unknown query parameter 'verbose' (/healthz takes none)",
        }
        for path, message in cases.items():
            status, body = self.svc.json(path)
            self.assertEqual(status, 400, path)
            self.assertEqual(body, {"error": {"code": "bad_request", "message": message}}, path)

    def test_any_frame_pair_equals_replay_of_that_pair(self):
        # The history holds the machine's pair; another pair is evaluated from the stored values
        # and rates, and equals what replay computes for it on the data path.
        pair = ["--reference", "base", "--tool", "y_slide"]
        expected = replay_jsonl(CIRCLE, *pair)
        status, page = self.svc.json("/api/v1/poses?reference=base&tool=y_slide&from=1&count=10000")
        self.assertEqual(status, 200)
        self.assertEqual(page["poses"], expected)
        self.assertEqual(page["poses"][-1]["reference_frame"], "base")
        self.assertIsNotNone(page["poses"][-1]["velocity"])
        status, pose = self.svc.json("/api/v1/pose?tool=x_slide")
        self.assertEqual(pose, replay_jsonl(CIRCLE, "--tool", "x_slide")[-1])
        status, pose = self.svc.json("/api/v1/pose?reference=spindle&tool=tool")
        self.assertEqual(pose, self.expected[-1])
        # Many pairs, more than the solvers kept: each still right.
        for tool in ["spindle", "x_slide", "y_slide", "tool", "base"] * 3:
            status, pose = self.svc.json(f"/api/v1/pose?reference=base&tool={tool}")
            self.assertEqual((status, pose["tool_frame"]), (200, tool))
        status, body = self.svc.json("/api/v1/pose?reference=nope")
        self.assertEqual(status, 400)
        self.assertEqual(body["error"], {"code": "bad_request", "message":
                         "reference: unknown frame 'nope' (frames: base, spindle, x_slide, y_slide, tool)"})
        raw = raw_request(self.svc.port, b"GET /api/v1/stream?tool=bogus HTTP/1.1\r\nHost: x\r\n\r\n",
                          one_response=True)
        self.assertTrue(raw.startswith(b"HTTP/1.1 400"), raw[:80])
        self.assertIn(b"tool: unknown frame 'bogus'", raw)

    def test_stream_of_another_frame_pair(self):
        expected = replay_jsonl(CIRCLE, "--reference", "base")
        with socket.create_connection(("127.0.0.1", self.svc.port)) as s:
            s.sendall(b"GET /api/v1/stream?reference=base&from=1&max_rate_hz=0 HTTP/1.1\r\nHost: x\r\n\r\n")
            s.settimeout(10)
            buf = b""
            while buf.count(b"\n\n") < 7:  # the response header, then whole events
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
        whole = buf[: buf.rindex(b"\n\n")].decode()
        events = [json.loads(line[6:]) for line in whole.splitlines() if line.startswith("data: ")]
        self.assertGreaterEqual(len(events), 5)
        self.assertEqual(events[:5], expected[:5])

    def test_history_bytes_are_what_the_readme_says(self):
        r, body = self.svc.get("/metrics")
        line = next(l for l in body.decode().splitlines() if l.startswith("toolpose_history_bytes "))
        self.assertEqual(float(line.split()[1]), 100000 * 8 * (20 + 3 * 3))  # 8·(20 + 3·axes) per pose

    def test_head_of_the_stream_gives_its_headers(self):
        r, body = self.svc.get("/api/v1/stream", method="HEAD")
        self.assertEqual(r.status, 200)
        self.assertEqual(r.getheader("Content-Type"), "text/event-stream")
        self.assertEqual(body, b"")

    def test_axes_machine_health_metrics_schemas(self):
        status, axes = self.svc.json("/api/v1/axes")
        self.assertEqual(status, 200)
        self.assertEqual(set(axes["axes"]), {"X", "Y", "C"})
        for name, a in axes["axes"].items():
            self.assertEqual(set(a), {"value", "unit", "time", "timestamp_ns", "age_ms", "stale", "updates"})
            self.assertEqual(a["updates"], 1201)
        self.assertEqual(axes["axes"]["C"]["unit"], "deg")
        self.assertEqual(axes["axes"]["X"]["value"], self.expected[-1]["joints"]["X"]["value"])
        status, m = self.svc.json("/api/v1/machine")
        self.assertEqual(m["format"], "toolpose-machine/1")
        self.assertEqual(m["name"], "mill-turn-xyc")
        self.assertEqual([j["name"] for j in m["joints"]], ["C", "X", "Y", "tool_mount"])
        layout = {a["joint"]: a for a in m["can_layout"]["axes"]}
        self.assertEqual(layout["X"]["id"], 0x181)
        self.assertEqual(layout["C"]["signal"], "C_ActualPosition")
        self.assertEqual(layout["C"]["factor"], 0.0001)
        # Saved and loaded back (can_layout is ignored on load): the same machine, the same pose.
        import shutil, subprocess, tempfile
        from harness import TOOLPOSE
        with tempfile.TemporaryDirectory() as d:
            saved = os.path.join(d, "served.json")
            with open(saved, "w") as f:
                json.dump(m, f)
            if "dbc" in m.get("can", {}):
                shutil.copy(os.path.join(SOURCE_DIR, "examples", "mill-turn.dbc"), os.path.join(d, m["can"]["dbc"]))
            args = ["fk", "X=40", "Y=5", "C=90"]
            again = subprocess.run([TOOLPOSE, *args, "--machine", saved], capture_output=True, text=True)
            self.assertEqual(again.returncode, 0, again.stderr)
            self.assertEqual(again.stdout, subprocess.run([TOOLPOSE, *args], capture_output=True, text=True).stdout)
            replayed = subprocess.run([TOOLPOSE, "replay", CIRCLE, "--machine", saved, "--format", "summary"],
                                      capture_output=True, text=True)
            self.assertEqual(replayed.returncode, 0, replayed.stderr)
            self.assertEqual(json.loads(replayed.stdout)["poses"], 1201)
        status, h = self.svc.json("/healthz")
        self.assertEqual(status, 200)
        self.assertEqual(h["source"], {"kind": "replay", "name": CIRCLE, "state": "finished", "detail": CIRCLE,
                                       "bus_state": "error_active"})  # docs/interface.md, "Bus state"
        self.assertEqual(h["status"], "degraded")  # finished: the axes are no longer fed
        self.assertEqual(h["frames_dropped"], 0)
        r, body = self.svc.get("/metrics")
        self.assertEqual(r.status, 200)
        self.assertTrue(r.getheader("Content-Type").startswith("text/plain; version=0.0.4"))
        text = body.decode()
        for name in ["toolpose_frames_received_total 3603", "toolpose_frames_decoded_total 3603",
                     "toolpose_frames_unmapped_total 0", "toolpose_frames_dropped_total 0",
                     "toolpose_decode_errors_total 0", "toolpose_poses_total 1201",
                     "toolpose_stream_clients 0", 'toolpose_http_requests_total{code="200"}',
                     'toolpose_pose_latency_seconds_bucket{le="+Inf"} 1201',
                     "toolpose_pose_latency_seconds_count 1201", "toolpose_pose_latency_seconds_sum"]:
            self.assertIn(name, text)

    def test_errors_have_json_bodies_and_codes(self):
        r, body = self.svc.get("/nope")
        self.assertEqual(r.status, 404)
        self.assertEqual(r.getheader("Content-Type"), "application/json")
        self.assertEqual(json.loads(body)["error"]["code"], "not_found")
        for method in ["POST", "PUT", "DELETE", "OPTIONS", "PATCH"]:
            r, body = self.svc.get("/api/v1/pose", method=method)
            self.assertEqual(r.status, 405, method)
            self.assertEqual(r.getheader("Allow"), "GET, HEAD")
            self.assertEqual(json.loads(body)["error"]["code"], "method_not_allowed")
        for path in ["/../etc/passwd", "/%2e%2e/etc/passwd", "/index.html", "//api/v1/pose"]:
            r, body = self.svc.get(path)
            self.assertEqual(r.status, 404, path)
        out = raw_request(self.svc.port, b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 9000 + b"\r\n\r\n")
        self.assertTrue(out.startswith(b"HTTP/1.1 431"), out[:80])
        self.assertIn(b'"code":"header_too_large"', out)
        out = raw_request(self.svc.port, b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\nContent-Length: 4\r\n\r\nabcd")
        self.assertTrue(out.startswith(b"HTTP/1.1 400"), out[:80])
        out = raw_request(self.svc.port, b"NOT A REQUEST\r\n\r\n")
        self.assertTrue(out.startswith(b"HTTP/1.1 400"), out[:80])

    def test_head_gives_headers_without_body(self):
        r, body = self.svc.get("/api/v1/pose", method="HEAD")
        self.assertEqual(r.status, 200)
        self.assertEqual(body, b"")
        r2, body2 = self.svc.get("/api/v1/pose")
        self.assertEqual(int(r.getheader("Content-Length")), len(body2))

    def test_dashboard_is_served_from_memory(self):
        r, body = self.svc.get("/")
        self.assertEqual(r.status, 200)
        self.assertTrue(r.getheader("Content-Type").startswith("text/html"))
        self.assertIn(b"EventSource", body)
        self.assertNotIn(b"http://", body.replace(b"http://127", b""))  # no CDN, nothing external

    def test_pipelined_requests_are_answered_in_order(self):
        out = raw_request(self.svc.port, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"
                                         b"GET /nope HTTP/1.1\r\nHost: x\r\n\r\n"
                                         b"GET /api/v1/axes HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        statuses = re.findall(rb"HTTP/1\.1 (\d{3}) ", out)
        self.assertEqual(statuses, [b"200", b"404", b"200"])

    def test_many_concurrent_keep_alive_clients(self):
        errors = []

        def client():
            try:
                c = self.svc.conn(timeout=20)
                for _ in range(5):
                    c.request("GET", "/api/v1/pose")
                    r = c.getresponse()
                    body = r.read()
                    if r.status != 200 or json.loads(body)["sequence"] != len(self.expected):
                        errors.append(r.status)
                c.close()
            except Exception as e:  # noqa: BLE001 — collected and reported below
                errors.append(repr(e))

        threads = [threading.Thread(target=client) for _ in range(200)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])


class BeforeTheFirstPose(unittest.TestCase):
    def test_503_until_every_axis_was_seen(self):
        path = os.path.join(os.environ.get("TMPDIR", "/tmp"), "toolposed-x-only.log")
        with open(path, "w") as f:
            f.write("(1765000000.000000) can0 181#801A060027000000\n")
        svc = Service("--replay", path, "--rate", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: finished(svc)))
            status, body = svc.json("/api/v1/pose")
            self.assertEqual(status, 503)
            self.assertEqual(body["error"]["code"], "no_pose")
            status, h = svc.json("/healthz")
            # Source time stopped at the recording's last frame: X is fresh there, C and Y never came.
            self.assertEqual(h["axes"], {"C": "missing", "X": "fresh", "Y": "missing"})
            self.assertEqual(h["status"], "degraded")
            status, axes = svc.json("/api/v1/axes")
            self.assertIsNone(axes["axes"]["C"]["value"])
            status, page = svc.json("/api/v1/poses")
            self.assertEqual((page["first_sequence"], page["last_sequence"], page["next_sequence"]), (1, 0, 1))
            # The detail and the log name the axes it waits for, and the frames that carry them.
            unheard = ("no pose: never heard C (id 0x183, signal C_AXIS.C_ActualPosition), "
                       "Y (id 0x182, signal Y_AXIS.Y_ActualPosition)")
            self.assertEqual(h["source"]["detail"], path + "; " + unheard)
        finally:
            svc.stop()
        self.assertIn("[warning] " + unheard, svc.proc_stderr)


def read_events(sock, count, timeout=10):
    """Reads `count` SSE events (dicts of field → value) after the response headers."""
    sock.settimeout(timeout)
    buf = b""
    while b"\r\n\r\n" not in buf:
        buf += sock.recv(65536)
    head, buf = buf.split(b"\r\n\r\n", 1)
    events = []
    comments = []
    deadline = time.time() + timeout
    while len(events) < count and time.time() < deadline:
        while b"\n\n" in buf and len(events) < count:
            block, buf = buf.split(b"\n\n", 1)
            fields = {}
            for line in block.decode().split("\n"):
                if line.startswith(":"):
                    comments.append(line)
                    continue
                k, _, v = line.partition(": ")
                fields[k] = v
            if fields:
                events.append(fields)
        if len(events) < count:
            chunk = sock.recv(65536)
            if not chunk:
                break
            buf += chunk
    return head, events


def open_stream(port, query="", headers=""):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(f"GET /api/v1/stream{query} HTTP/1.1\r\nHost: x\r\n{headers}\r\n".encode())
    return s


class Stream(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.svc = Service("--replay", CIRCLE, "--rate", "1", "--loop")
        assert cls.svc.wait_for(lambda: cls.svc.json("/api/v1/pose")[0] == 200)

    @classmethod
    def tearDownClass(cls):
        cls.svc.stop()

    def test_event_format(self):
        s = open_stream(self.svc.port, "?max_rate_hz=0")
        head, events = read_events(s, 5)
        s.close()
        self.assertIn(b"Content-Type: text/event-stream", head)
        self.assertEqual(len(events), 5)
        for e in events:
            self.assertEqual(e["event"], "pose")
            pose = json.loads(e["data"])
            self.assertEqual(int(e["id"]), pose["sequence"])
        ids = [int(e["id"]) for e in events]
        self.assertEqual(ids, list(range(ids[0], ids[0] + 5)))  # every pose, in order

    def test_streams_share_one_render_that_equals_each_clients_own(self):
        # Two streams of every pose, one of another frame pair, one decimated: the events each
        # gets (written from buffers rendered once and shared) are the pose objects that
        # /api/v1/poses renders for that client alone.
        queries = ["?max_rate_hz=0", "?max_rate_hz=0", "?max_rate_hz=0&reference=base&tool=y_slide",
                   "?max_rate_hz=20"]
        socks = [open_stream(self.svc.port, q) for q in queries]
        got = [read_events(s, 30)[1] for s in socks]
        for s in socks:
            s.close()
        compared = 0
        for query, events in zip(queries, got):
            self.assertEqual(len(events), 30, query)
            frames = query.split("max_rate_hz=")[1].split("&", 1)[1:] or [""]
            for e in events:
                status, page = self.svc.json(f"/api/v1/poses?from={e['id']}&count=1&{frames[0]}")
                self.assertEqual(status, 200)
                if not page["poses"] or page["poses"][0]["sequence"] != int(e["id"]):
                    continue  # no longer in the history
                self.assertEqual(json.loads(e["data"]), page["poses"][0], query)
                compared += 1
        self.assertGreater(compared, 100)
        # The two every-pose streams got the same bytes for the poses both got.
        a = {e["id"]: e["data"] for e in got[0]}
        both = [e for e in got[1] if e["id"] in a]
        self.assertGreater(len(both), 0)
        for e in both:
            self.assertEqual(e["data"], a[e["id"]])
        self.assertNotEqual(json.loads(got[2][0]["data"])["reference_frame"], "spindle")

    def test_decimation(self):
        s = open_stream(self.svc.port, "?max_rate_hz=10")
        start = time.time()
        head, events = read_events(s, 12, timeout=3)
        elapsed = time.time() - start
        s.close()
        ids = [int(e["id"]) for e in events]
        # 200 poses/s decimated to 10/s: 12 events take about a second and skip ~20 poses each.
        self.assertGreater(elapsed, 0.9)
        self.assertGreater(ids[-1] - ids[0], 11 * 10)
        r, body = self.svc.get("/metrics")
        self.assertNotIn(b"toolpose_stream_events_decimated_total 0\n", body)

    def test_resume_with_last_event_id(self):
        status, pose = self.svc.json("/api/v1/pose")
        last = pose["sequence"] - 50
        s = open_stream(self.svc.port, "", f"Last-Event-ID: {last}\r\n")
        head, events = read_events(s, 60)
        s.close()
        ids = [int(e["id"]) for e in events]
        self.assertEqual(ids[:50], list(range(last + 1, last + 51)))  # resent from history
        s = open_stream(self.svc.port, f"?from={last}&max_rate_hz=0")
        head, events = read_events(s, 3)
        s.close()
        self.assertEqual(int(events[0]["id"]), last)

    def test_a_stalled_client_does_not_slow_the_others(self):
        stalled = socket.socket()
        stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stalled.connect(("127.0.0.1", self.svc.port))
        stalled.sendall(b"GET /api/v1/stream?max_rate_hz=0 HTTP/1.1\r\nHost: x\r\n\r\n")  # never read
        # Its buffers fill up: the service's socket holds what the stalled one does not take.
        self.assertTrue(wait_until(lambda: unsent_bytes(self.svc.port, stalled.getsockname()[1]) >= 4096, 10))
        worst = 0
        for _ in range(20):
            t = time.time()
            status, pose = self.svc.json("/api/v1/pose")
            worst = max(worst, time.time() - t)
            self.assertEqual(status, 200)
        s = open_stream(self.svc.port, "?max_rate_hz=0")
        head, events = read_events(s, 20, timeout=5)
        s.close()
        stalled.close()
        self.assertEqual(len(events), 20)
        self.assertLess(worst, 1.0)


FIVE_AXIS = data("examples/machines/mill-turn-5axis.json")
TOOL_CHANGES = data("examples/recordings/mill-turn-5axis-tool-change.log")


class Tools(unittest.TestCase):
    """docs/interface.md, "Tools": every pose of a recording with tool changes, as the history
    keeps it, equals `toolpose replay` (tool objects included); /api/v1/tools serves the table."""

    def test_the_history_keeps_each_poses_tool(self):
        svc = Service("--machine", FIVE_AXIS, "--replay", TOOL_CHANGES, "--rate", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: finished(svc)))
            expected = replay_jsonl(TOOL_CHANGES, "--machine", FIVE_AXIS)
            got = []
            start = 1
            while len(got) < len(expected):
                status, page = svc.json(f"/api/v1/poses?from={start}&count=1000")
                self.assertEqual(status, 200)
                got += page["poses"]
                start = page["poses"][-1]["sequence"] + 1
            self.assertEqual(got, expected)
            self.assertEqual({p["tool"]["number"] for p in got}, {1, 2, 7})
            status, tools = svc.json("/api/v1/tools")
            self.assertEqual(status, 200)
            self.assertEqual(tools["table"], "mill-turn-5axis.tbl")
            self.assertEqual(tools["active"], {"source": "signal", "signal": "PLC_ToolState.ActiveTool"})
            self.assertEqual([t["number"] for t in tools["tools"]], [1, 2, 3, 7, 12])
            self.assertEqual(tools["tools"][3], {"number": 7, "pocket": 7, "offset": [0.0, 0.0, 142.125],
                                                 "diameter": 8.0, "comment": "M8 tap"})
            self.assertEqual(tools["tool"], expected[-1]["tool"])
            status, m = svc.json("/api/v1/machine")
            self.assertEqual(m["tools"]["mount_frame"], "tool_mount")
            self.assertEqual(len(m["tools"]["table"]), 5)
            r, body = svc.get("/metrics")
            line = next(l for l in body.decode().splitlines() if l.startswith("toolpose_history_bytes "))
            self.assertEqual(float(line.split()[1]), 100000 * (8 * (20 + 3 * 5) + 4))  # + 4 bytes: the tool
            metrics = dict(l.split() for l in body.decode().splitlines() if l.startswith("toolpose_tool_"))
            self.assertEqual(metrics, {"toolpose_tool_changes_total": "3", "toolpose_tool_errors_total": "0"})
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_a_machine_without_tools_has_no_tools_endpoint_and_refuses_tool_number(self):
        svc = Service("--replay", CIRCLE, "--rate", "0")
        try:
            status, body = svc.json("/api/v1/tools")
            self.assertEqual(status, 404)
            self.assertEqual(body["error"]["code"], "not_found")
            status, pose = svc.json("/api/v1/pose")
            self.assertNotIn("tool", pose)
        finally:
            svc.stop()
        with self.assertRaises(RuntimeError) as e:
            Service("--replay", CIRCLE, "--tool-number", "3")
        self.assertIn("--tool-number: machine 'mill-turn-xyc' has no tools", str(e.exception))

    def test_tool_number_sets_the_tool_of_a_machine_without_a_tool_signal(self):
        import tempfile
        with open(FIVE_AXIS) as f:
            machine = json.load(f)
        del machine["tools"]["active"]
        machine["can"]["dbc"] = data("examples/machines/mill-turn-5axis.dbc")
        machine["tools"]["table"] = data("examples/machines/mill-turn-5axis.tbl")
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump(machine, f)
        try:
            svc = Service("--machine", f.name, "--replay", TOOL_CHANGES, "--rate", "0", "--tool-number", "3")
            try:
                self.assertTrue(svc.wait_for(lambda: finished(svc)))
                status, pose = svc.json("/api/v1/pose")
                self.assertEqual(pose["tool"]["number"], 3)
                self.assertEqual(pose["tool"]["offset"], [0.0, 0.0, 88.0])
                expected = replay_jsonl(TOOL_CHANGES, "--machine", f.name, "--tool-number", "3")[-1]
                self.assertEqual(pose, expected)
                status, tools = svc.json("/api/v1/tools")
                self.assertEqual(tools["active"], {"source": "option"})
            finally:
                svc.stop()
        finally:
            os.unlink(f.name)


class Shutdown(unittest.TestCase):
    def test_sigterm_closes_streams_and_exits_zero(self):
        svc = Service("--demo")
        self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[0] == 200))
        s = open_stream(svc.port, "?max_rate_hz=0")
        read_events(s, 2)
        code = svc.stop(signal.SIGTERM)
        self.assertEqual(code, 0)
        s.settimeout(5)
        rest = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break  # closed cleanly
            rest += chunk
        s.close()

    def test_sigint_exits_zero(self):
        svc = Service("--demo")
        self.assertEqual(svc.stop(signal.SIGINT), 0)

    def test_usage_errors(self):
        import subprocess
        from harness import TOOLPOSED
        for args in [[], ["--replay", "x", "--can", "vcan0"], ["--demo", "--listen", "nonsense"],
                     ["--demo", "--history", "0"], ["--bogus"]]:
            r = subprocess.run([TOOLPOSED, *args], capture_output=True, timeout=10)
            self.assertEqual(r.returncode, 2, args)
        r = subprocess.run([TOOLPOSED, "--help"], capture_output=True, timeout=10)
        self.assertEqual(r.returncode, 0)
        r = subprocess.run([TOOLPOSED, "--version"], capture_output=True, timeout=10, text=True)
        self.assertEqual(r.returncode, 0)
        self.assertRegex(r.stdout, r"^toolposed \d+\.\d+\.\d+")
        r = subprocess.run([TOOLPOSED, "--demo", "--listen", "no-such-host.invalid:0"], capture_output=True,
                           timeout=20, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("--listen: cannot resolve 'no-such-host.invalid'", r.stderr)

    def test_listen_takes_host_names_and_ipv6(self):
        import subprocess
        from harness import TOOLPOSED
        for listen, shown in [("localhost:0", "http://127.0.0.1:"), ("[::1]:0", "http://[::1]:")]:
            p = subprocess.Popen([TOOLPOSED, "--demo", "--listen", listen], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
            line = p.stdout.readline()
            p.send_signal(signal.SIGTERM)
            self.assertEqual(p.wait(timeout=10), 0)
            self.assertTrue(line.startswith("toolposed: listening on " + shown), (listen, line))


if __name__ == "__main__":
    unittest.main()
