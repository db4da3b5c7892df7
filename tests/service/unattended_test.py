"""A month without a visit (docs/interface.md, "Running unattended"): a stop that never hangs, a
stream that outlives a restart, standard input read once, systemd's protocol, the bus state,
logs that never flood. Each test failed before its fix."""
import json
import os
import re
import signal
import socket
import ssl
import subprocess
import tempfile
import time
import unittest

from harness import Service, TOOLPOSED, data, unsent_bytes, wait_until
from http_test import open_stream, read_events

CIRCLE = data("examples/recordings/circle.log")


def metric(svc, name, token=None):
    _, body = svc.get("/metrics", headers={"Authorization": f"Bearer {token}"} if token else None)
    for line in body.decode().splitlines():
        if line.startswith(name + " ") or line.startswith(name + "{") and line.split(" ")[0] == name:
            return float(line.rsplit(" ", 1)[1])
    return None


def read_headers(sock, timeout=10):
    sock.settimeout(timeout)
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(1)
        if not chunk:
            raise AssertionError("closed before the headers")
        buf += chunk
    return buf


class Stop(unittest.TestCase):
    def test_sigterm_with_a_stream_client_that_stopped_reading_exits_within_5_s(self):
        svc = Service("--replay", CIRCLE, "--rate", "0", "--loop")
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connect: a small window
        s.connect(("127.0.0.1", svc.port))
        s.sendall(b"GET /api/v1/stream?max_rate_hz=0&from=1 HTTP/1.1\r\nHost: x\r\n\r\n")
        read_headers(s)
        # The service's send buffer fills: the stream's write waits for a reader that never reads.
        self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_stream_events_sent_total") > 200, 10))
        # The write blocks on the full buffers: the service's socket holds what the peer's shut
        # window does not take.
        self.assertTrue(wait_until(lambda: unsent_bytes(svc.port, s.getsockname()[1]) >= 4096, 10))
        t0 = time.monotonic()
        code = svc.stop(signal.SIGTERM, timeout=20)
        elapsed = time.monotonic() - t0
        s.close()
        self.assertEqual(code, 0)
        self.assertLess(elapsed, 5.0)

    def test_sigterm_while_the_replay_waits_on_standard_input(self):
        r, w = os.pipe()
        svc = Service("--replay", "-", "--rate", "0", stdin=r)
        os.close(r)
        try:
            with open(CIRCLE, "rb") as f:
                head = f.read()[:4000]  # a few frames, and the pipe stays open
            os.write(w, head)
            # The source has read what was written (handed on in batches of 64 frames: the first
            # batch shows it) and waits in a read on the pipe for the rest.
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_frames_received_total") > 0))
            t0 = time.monotonic()
            self.assertEqual(svc.stop(timeout=20), 0)
            self.assertLess(time.monotonic() - t0, 5.0)
        finally:
            os.close(w)


class StandardInput(unittest.TestCase):
    def replay_stdin(self, data, frames):
        svc = Service("--replay", "-", "--rate", "0", stdin=subprocess.PIPE)
        svc.proc.stdin.write(data)
        svc.proc.stdin.close()
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["source"]["state"] == "finished", 20))
            self.assertEqual(metric(svc, "toolpose_frames_received_total"), frames)
            self.assertEqual(svc.json("/api/v1/poses?count=1")[1]["first_sequence"], 1)
        finally:
            self.assertEqual(svc.stop(), 0)

    def circle(self):
        with open(CIRCLE, "rb") as f:
            text = f.read()
        return text, sum(1 for line in text.splitlines() if line.startswith(b"("))

    def test_replay_from_standard_input_loses_no_frame(self):
        text, frames = self.circle()
        self.replay_stdin(text, frames)

    def test_gzip_on_standard_input(self):
        import gzip
        text, frames = self.circle()
        self.replay_stdin(gzip.compress(text), frames)


class StreamAfterRestart(unittest.TestCase):
    def test_a_last_event_id_of_an_earlier_start_gets_reset_then_live_events(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/api/v1/pose")[0] == 200))
            s = open_stream(svc.port, "?max_rate_hz=0", "Last-Event-ID: 987654321\r\n")
            head, events = read_events(s, 3, timeout=5)
            s.close()
            self.assertEqual(len(events), 3, "the stream waited out the old id")
            self.assertEqual(events[0]["event"], "reset")
            reset = json.loads(events[0]["data"])
            self.assertEqual(list(reset), ["next_sequence"])
            self.assertEqual(int(events[0]["id"]), reset["next_sequence"] - 1)
            self.assertEqual(events[1]["event"], "pose")
            self.assertGreaterEqual(int(events[1]["id"]), reset["next_sequence"])
            self.assertEqual(int(events[2]["id"]), int(events[1]["id"]) + 1)
            # ?from= beyond the next sequence stays out_of_range.
            r, body = svc.get("/api/v1/stream?from=987654321")
            self.assertEqual(r.status, 400)
            self.assertEqual(json.loads(body)["error"]["code"], "out_of_range")
            # An id the history still holds resumes as before: no reset.
            s = open_stream(svc.port, "?max_rate_hz=0", f"Last-Event-ID: {reset['next_sequence'] - 1}\r\n")
            _, events = read_events(s, 1, timeout=5)
            s.close()
            self.assertEqual(events[0]["event"], "pose")
            self.assertEqual(int(events[0]["id"]), reset["next_sequence"])
        finally:
            svc.stop()


class BusState(unittest.TestCase):
    """Error frames decoded into the bus state (docs/interface.md, "Bus state"), from a recording
    as candump logs them (the error flag 0x20000000 in the id)."""

    def recording(self, *error_lines):
        lines = [l for l in open(CIRCLE).read().splitlines() if l.startswith("(")]
        t0 = float(lines[0][1:lines[0].index(")")])
        out, step = [], len(lines) // (len(error_lines) + 1)
        for k, err in enumerate(error_lines):
            out += lines[k * step:(k + 1) * step]
            t = float(out[-1][1:out[-1].index(")")]) + 0.0001
            out.append(f"({t:.6f}) can0 {err}")
        out += lines[len(error_lines) * step:]
        f = tempfile.NamedTemporaryFile("w", suffix=".log", delete=False)
        f.write("\n".join(out) + "\n")
        f.close()
        self.addCleanup(os.unlink, f.name)
        return f.name

    def run_to_end(self, path):
        svc = Service("--replay", path, "--rate", "0")
        self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["source"]["state"] == "finished", 20))
        return svc

    def test_a_clean_bus_is_error_active(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop")
        self.addCleanup(svc.stop)
        self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
        self.assertEqual(svc.json("/healthz")[1]["source"]["bus_state"], "error_active")

    def test_warning_bus_off_and_passive_from_a_recording(self):
        path = self.recording("20000004#0008000000000000",   # controller: TX warning
                              "20000040#0000000000000000",   # bus-off (frames after it: back)
                              "20000200#0000000000000081")   # counters: RX 129, error passive
        svc = self.run_to_end(path)
        health = svc.json("/healthz")[1]
        self.assertEqual(health["source"]["bus_state"], "error_passive")
        self.assertEqual(health["status"], "degraded")
        for cls, n in (("controller", 1), ("bus_off", 1), ("counters", 1), ("protocol", 0)):
            self.assertEqual(metric(svc, f'toolpose_can_error_frames_total{{class="{cls}"}}'), n, cls)
        self.assertEqual(metric(svc, "toolpose_error_frames_total"), 3)
        t0 = time.monotonic()
        self.assertEqual(svc.stop(), 0)
        self.assertLess(time.monotonic() - t0, 2.0)  # nothing left to wait for: no deadline waited out
        self.assertNotIn("still busy", svc.proc_stderr)
        self.assertIn("bus error_warning (was error_active)", svc.proc_stderr)
        self.assertIn("bus bus_off (was error_warning)", svc.proc_stderr)
        self.assertIn("bus error_passive (was error_active)", svc.proc_stderr)


def token_file(text):
    f = tempfile.NamedTemporaryFile("w", suffix=".tokens", delete=False)
    f.write(text)
    f.close()
    os.chmod(f.name, 0o600)
    return f.name


class Logs(unittest.TestCase):
    """A warning that repeats is logged at most once a second per kind; the next line says how
    many were not logged."""

    def test_a_burst_of_refused_tokens_logs_a_line_a_second(self):
        tokens = token_file("reader read r-0123456789abcdef\n")
        self.addCleanup(os.unlink, tokens)
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--api-tokens", tokens, "--read-needs-token")
        try:
            t0 = time.monotonic()
            for _ in range(200):
                r, _ = svc.get("/api/v1/pose")
                self.assertEqual(r.status, 401)
            burst = time.monotonic() - t0  # a second or so; longer under the sanitizers
            self.assertGreaterEqual(metric(svc, "toolpose_log_lines_suppressed_total", "r-0123456789abcdef"),
                                    200 - (int(burst) + 2))
            # A second later the next line of the kind says how many were held back.
            time.sleep(1.1)  # the limiter's own window, not a wait for a condition
            self.assertEqual(svc.get("/api/v1/pose")[0].status, 401)
        finally:
            self.assertEqual(svc.stop(), 0)
        lines = [l for l in svc.proc_stderr.splitlines() if "http: 401 GET /api/v1/pose" in l]
        self.assertLessEqual(len(lines), int(burst) + 3, lines)  # a line a second, and the one after
        self.assertRegex(lines[-1], r"\((\d+) more not logged in the last second\)")
        held = sum(int(re.search(r"\((\d+) more", l).group(1)) for l in lines if "more not logged" in l)
        self.assertEqual(held + len(lines), 201)  # every refusal logged or counted in a line


class Reload(unittest.TestCase):
    def test_sighup_reloads_the_token_file(self):
        tokens = token_file("old read old-0123456789abcdef\n")
        self.addCleanup(os.unlink, tokens)
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--api-tokens", tokens, "--read-needs-token")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.get("/api/v1/axes", headers={
                "Authorization": "Bearer old-0123456789abcdef"})[0].status == 200))
            with open(tokens, "w") as f:
                f.write("new read new-0123456789abcdef\n")
            svc.proc.send_signal(signal.SIGHUP)
            self.assertTrue(svc.wait_for(lambda: svc.get("/api/v1/axes", headers={
                "Authorization": "Bearer new-0123456789abcdef"})[0].status == 200))
            self.assertEqual(svc.get("/api/v1/axes", headers={
                "Authorization": "Bearer old-0123456789abcdef"})[0].status, 401)
            # A file that does not load keeps the tokens in use ...
            with open(tokens, "w") as f:
                f.write("broken line\n")
            svc.proc.send_signal(signal.SIGHUP)
            self.assertTrue(svc.wait_for(lambda: metric(svc, 'toolpose_reloads_total{result="failed"}',
                                                        "new-0123456789abcdef") == 1))
            # ... and the next good one loads.
            with open(tokens, "w") as f:
                f.write("third read third-0123456789abcdef\n")
            os.chmod(tokens, 0o600)
            svc.proc.send_signal(signal.SIGHUP)
            self.assertTrue(svc.wait_for(lambda: svc.get("/api/v1/axes", headers={
                "Authorization": "Bearer third-0123456789abcdef"})[0].status == 200))
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertEqual(svc.proc_stderr.count("SIGHUP: tokens reloaded: 1 from"), 2)
        self.assertIn("the tokens in use are kept", svc.proc_stderr)


class MqttTopic(unittest.TestCase):
    def test_a_wildcard_in_the_topic_prefix_is_refused_at_the_start(self):
        for topic in ("plant/+/mill", "plant/#"):
            r = subprocess.run([TOOLPOSED, "--listen", "127.0.0.1:0", "--demo", "--mqtt", "mqtt://127.0.0.1:1",
                                "--mqtt-topic", topic], capture_output=True, text=True, timeout=20)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn(f"--mqtt-topic '{topic}': a topic to publish to cannot hold the wildcards + or #",
                          r.stderr)


class Bodies(unittest.TestCase):
    """A body too large is answered 413 over HTTP and HTTPS, and the client can read it: the
    rest of the request is read and thrown away before the close (nginx's lingering close)."""

    def put(self, sock, size):
        head = (f"PUT /api/v1/tool HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                f"Content-Length: {size}\r\n\r\n").encode()
        sock.sendall(head + b"x" * size)
        out = b""
        sock.settimeout(10)
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                return out
            out += chunk

    def test_plain(self):
        svc = Service("--demo")
        try:
            for size in (70_000, 1_000_000):
                s = socket.create_connection(("127.0.0.1", svc.port))
                out = self.put(s, size)
                s.close()
                self.assertTrue(out.startswith(b"HTTP/1.1 413 "), (size, out[:100]))
                self.assertIn(b"payload_too_large", out)
        finally:
            self.assertEqual(svc.stop(), 0)

    def https_service(self, *args):
        """toolposed --demo over HTTPS with a certificate of the test's own; (service, context)."""
        from tls_test import Pki
        pki = Pki()
        self.addCleanup(pki.close)
        cert, key = pki.issue("server")
        ctx = pki.client_context()
        return Service("--demo", "--tls-cert", cert, "--tls-key", key, *args, tls=ctx), ctx

    def test_https(self):
        svc, ctx = self.https_service()
        try:
            for size in (70_000, 1_000_000):
                raw = socket.create_connection(("127.0.0.1", svc.port))
                s = ctx.wrap_socket(raw, server_hostname="localhost")
                out = self.put(s, size)
                s.close()
                self.assertTrue(out.startswith(b"HTTP/1.1 413 "), (size, out[:100]))
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_https_connections_beyond_the_cap_are_closed_at_once(self):
        svc, _ = self.https_service("--max-connections", "2")
        socks = []
        try:
            for _ in range(2):  # the cap, held by connections that never send a ClientHello
                socks.append(socket.create_connection(("127.0.0.1", svc.port)))
            # Beyond it: a few are handshaken to hear 503 busy, the rest closed at once, so that
            # the cap bounds descriptors over TLS too (each used to wait for its handshake).
            extra = [socket.create_connection(("127.0.0.1", svc.port)) for _ in range(40)]
            socks += extra
            closed = 0
            for s in extra:
                s.settimeout(0.5)
                try:
                    if s.recv(1) == b"":
                        closed += 1
                except (socket.timeout, ConnectionResetError):
                    pass
            self.assertGreaterEqual(closed, 40 - 8)
            for s in socks:
                s.close()
            socks = []

            def refused():
                try:
                    return metric(svc, "toolpose_http_connections_refused_total")
                except (OSError, ssl.SSLError):
                    return None  # the places free up as the server sees the closes
            self.assertTrue(svc.wait_for(lambda: (refused() or 0) >= 32))
        finally:
            for s in socks:
                s.close()
            self.assertEqual(svc.stop(), 0)


class Systemd(unittest.TestCase):
    """The notification protocol against a NOTIFY_SOCKET the test binds, as systemd does."""

    def test_ready_status_watchdog_and_stopping(self):
        d = tempfile.mkdtemp(prefix="toolpose-notify-")
        path = os.path.join(d, "notify")
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        sock.bind(path)
        self.addCleanup(sock.close)
        env = {"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "400000"}
        old = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            svc = Service("--replay", CIRCLE, "--rate", "1", "--loop")
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k)
                else:
                    os.environ[k] = v
        messages = []

        def receive(until, timeout=10):
            sock.settimeout(timeout)
            deadline = time.time() + timeout
            while time.time() < deadline:
                messages.append(sock.recv(4096).decode())
                if until(messages):
                    return True
            return False
        try:
            self.assertTrue(receive(lambda m: any(x.startswith("READY=1\n") for x in m)))
            ready = next(x for x in messages if x.startswith("READY=1"))
            self.assertRegex(ready, r"STATUS=source replay .*circle.log \((up|missing|finished)\); \d+ poses/s")
            # WATCHDOG=1 every half WatchdogSec (200 ms): five within 2 s.
            self.assertTrue(receive(lambda m: sum("WATCHDOG=1" in x for x in m) >= 5, 5))
            self.assertTrue(receive(lambda m: any("poses/s" in x and "(up)" in x for x in m), 10))
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertTrue(receive(lambda m: any(x.startswith("STOPPING=1") for x in m), 5))
        self.assertIn("systemd: watchdog every 400 ms", svc.proc_stderr)

    def test_the_shipped_unit_is_type_notify_with_a_watchdog(self):
        unit = open(data("deploy/toolposed.service")).read()
        self.assertRegex(unit, r"(?m)^Type=notify$")
        self.assertRegex(unit, r"(?m)^WatchdogSec=\d+")
        self.assertRegex(unit, r"(?m)^NotifyAccess=main$")


if __name__ == "__main__":
    unittest.main()
