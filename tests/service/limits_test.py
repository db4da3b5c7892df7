"""Limits on every port (docs/interface.md, "Limits"), tried as a misbehaving peer on loopback would:
the HTTP connection cap (503 busy), SHDR's 16 agents and 4096-byte lines (the service's memory
stays bounded), and a stop that ends within 5 s with a broker that never answers."""
import os
import signal
import socket
import time
import unittest

from harness import Service, data, raw_request, toolposed_fails, wait_until

CIRCLE = data("examples/recordings/circle.log")


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS")


def shdr_port(svc):
    return int(svc.json("/healthz")[1]["shdr"]["listen"].rsplit(":", 1)[1])


def metric(svc, name):
    r, body = svc.get("/metrics")
    for line in body.decode().splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise AssertionError(f"no {name}")


class Limits(unittest.TestCase):
    def test_one_connection_over_the_cap_is_answered_busy(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--max-connections", "4")
        held = []
        try:
            for _ in range(4):  # idle keep-alive connections: each holds its place
                s = socket.create_connection(("127.0.0.1", svc.port), timeout=5)
                held.append(s)
            # Once the service has accepted the four, the next request is answered busy.
            out = b""

            def busy():
                nonlocal out
                out = raw_request(svc.port, b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\n\r\n")
                return out.startswith(b"HTTP/1.1 503 ")

            wait_until(busy, 10)
            self.assertTrue(out.startswith(b"HTTP/1.1 503 "), out[:200])
            self.assertIn(b'"code":"busy"', out)
            self.assertIn(b"Connection: close", out)
            for s in held:
                s.close()
            held = []
            # Places come back as connections close.
            def answered():
                nonlocal out
                out = raw_request(svc.port, b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
                return out.startswith(b"HTTP/1.1 200 ")

            wait_until(answered, 5, every=0.1)
            self.assertTrue(out.startswith(b"HTTP/1.1 200 "), out[:200])
            self.assertGreaterEqual(metric(svc, "toolpose_http_connections_refused_total"), 1)
        finally:
            for s in held:
                s.close()
            self.assertEqual(svc.stop(), 0)

    def test_a_stream_client_that_stops_reading_is_dropped_after_ten_seconds(self):
        svc = Service("--replay", data("examples/recordings/circle.log"), "--rate", "20", "--loop")
        try:
            stuck = socket.socket()
            stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # fills in a moment
            stuck.connect(("127.0.0.1", svc.port))
            stuck.sendall(b"GET /api/v1/stream?max_rate_hz=0 HTTP/1.1\r\nHost: x\r\n\r\n")
            # A reading client beside it is not held up, and gets every event in order.
            reader = socket.create_connection(("127.0.0.1", svc.port))
            reader.sendall(b"GET /api/v1/stream?max_rate_hz=0 HTTP/1.1\r\nHost: x\r\n\r\n")
            reader.settimeout(1)
            start = time.time()
            dropped = lambda: "toolpose_stream_clients_dropped_total 1\n" in svc.get("/metrics")[1].decode()
            data_read = b""
            while not dropped() and time.time() - start < 40:
                try:
                    data_read += reader.recv(1 << 20)
                except socket.timeout:
                    pass
            elapsed = time.time() - start
            self.assertTrue(dropped(), "the stuck client was not dropped")
            self.assertGreaterEqual(elapsed, 10)
            ids = [int(line[4:]) for line in data_read.decode(errors="replace").split("\n")
                   if line.startswith("id: ") and line[4:].isdigit()]
            self.assertGreater(len(ids), 1000)
            self.assertEqual(ids, list(range(ids[0], ids[0] + len(ids))))
            self.assertIn("toolpose_stream_clients 1\n", svc.get("/metrics")[1].decode())
            stuck.close()
            reader.close()
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertIn("stream client: a write took too long; disconnected", svc.proc_stderr)

    def test_stream_coalesce_ms_is_checked(self):
        for bad in ("-1", "1001", "x"):
            r = toolposed_fails("--replay", data("examples/recordings/circle.log"), "--stream-coalesce-ms", bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("--stream-coalesce-ms", r.stderr)

    def test_shdr_drops_an_agent_whose_line_never_ends_and_memory_stays_bounded(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--shdr", "0")
        try:
            port = shdr_port(svc)
            before = rss_kb(svc.proc.pid)
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            sent = 0
            chunk = b"x" * 65536
            try:
                while sent < 50 * 1024 * 1024:  # 50 MB without a newline
                    s.sendall(chunk)
                    sent += len(chunk)
            except (BrokenPipeError, ConnectionResetError):
                pass  # dropped: what should happen
            s.close()
            self.assertLess(sent, 50 * 1024 * 1024, "the adapter read 50 MB of one line")
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_shdr_agents_dropped_total") >= 1))
            self.assertLess(rss_kb(svc.proc.pid) - before, 8 * 1024)  # not the 47 MB of before
            # And the adapter still serves agents.
            a = socket.create_connection(("127.0.0.1", port), timeout=5)
            self.assertIn(b"|avail|", a.recv(65536))
            a.close()
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertIn("sent a line longer than 4096 bytes", svc.proc_stderr)

    def test_shdr_serves_sixteen_agents_and_closes_the_seventeenth(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--shdr", "0")
        agents = []
        try:
            port = shdr_port(svc)
            for _ in range(16):
                a = socket.create_connection(("127.0.0.1", port), timeout=5)
                self.assertIn(b"|avail|", a.recv(65536))
                agents.append(a)
            extra = socket.create_connection(("127.0.0.1", port), timeout=5)
            self.assertEqual(extra.recv(65536), b"")  # closed without a line
            extra.close()
            self.assertEqual(metric(svc, "toolpose_shdr_agents_refused_total"), 1)
            agents.pop().close()
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["shdr"]["agents"] == 15))
            again = socket.create_connection(("127.0.0.1", port), timeout=5)
            self.assertIn(b"|avail|", again.recv(65536))
            again.close()
        finally:
            for a in agents:
                a.close()
            self.assertEqual(svc.stop(), 0)

    def test_a_stop_ends_within_five_seconds_with_a_broker_that_never_answers(self):
        # A "broker" whose listen backlog is full: the kernel drops further SYNs, so a connect
        # neither succeeds nor fails for minutes.
        blackhole = socket.socket()
        blackhole.bind(("127.0.0.1", 0))
        blackhole.listen(0)
        port = blackhole.getsockname()[1]
        fillers = []
        for _ in range(4):
            f = socket.socket()
            f.setblocking(False)
            f.connect_ex(("127.0.0.1", port))
            fillers.append(f)
        try:
            # The same for the PostgreSQL historian, with a connect_timeout longer than the stop.
            for sink, args in (("mqtt", ["--mqtt", f"mqtt://127.0.0.1:{port}"]),
                               ("postgres", ["--postgres", f"host=127.0.0.1 port={port} dbname=x user=x "
                                             "connect_timeout=60"])):
                svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", *args)
                self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1][sink]["state"] == "connecting"))
                status, h = svc.json("/healthz")
                self.assertEqual(h[sink]["state"], "connecting", sink)
                start = time.time()
                self.assertEqual(svc.stop(signal.SIGTERM, timeout=10), 0)
                self.assertLess(time.time() - start, 5, sink)
        finally:
            for f in fillers:
                f.close()
            blackhole.close()


if __name__ == "__main__":
    unittest.main()
