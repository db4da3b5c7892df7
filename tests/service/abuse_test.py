"""HTTP abuse against a live toolposed: slowloris, connection storms, oversized headers, odd
methods, traversal, pipelining, half-closed sockets, and a thousand keep-alive connections with a
hundred stream clients of which half stop reading — it keeps answering, memory stays bounded."""
import os
import re
import selectors
import socket
import time
import unittest

from harness import Service, data, read_to_end


def rss_kb(pid, field="VmRSS"):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


class Abuse(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # 1000 keep-alive connections and 100 streams: above the default cap of 512 (the cap has a
        # test of its own, limits_test.py).
        cls.svc = Service("--replay", data("examples/recordings/circle.log"), "--rate", "4", "--loop",
                          "--max-connections", "2000")
        assert cls.svc.wait_for(lambda: cls.svc.json("/api/v1/pose")[0] == 200)

    @classmethod
    def tearDownClass(cls):
        cls.assertEqual(unittest.TestCase(), cls.svc.stop(), 0)

    def assert_serving(self):
        status, pose = self.svc.json("/api/v1/pose")
        self.assertEqual(status, 200)

    def test_slowloris_is_timed_out(self):
        s = socket.create_connection(("127.0.0.1", self.svc.port))
        start = time.time()
        request = b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 100
        closed = False
        for byte in request:
            try:
                s.send(bytes([byte]))
            except OSError:
                closed = True
                break
            s.settimeout(0.2)
            try:
                if s.recv(1) == b"":
                    closed = True
                    break
            except socket.timeout:
                pass
            if time.time() - start > 40:
                break
            self.assert_serving() if int(time.time() - start) % 5 == 0 else None
        took = time.time() - start
        s.close()
        self.assertTrue(closed, "a client dribbling its headers was never cut off")
        self.assertLess(took, 25)  # the 15 s request timeout, not the client, decides
        self.assert_serving()

    def test_ten_thousand_connect_close_cycles(self):
        for i in range(10000):
            s = socket.create_connection(("127.0.0.1", self.svc.port))
            if i % 3 == 0:
                s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            s.close()
        self.assert_serving()

    def test_oversized_headers_methods_traversal(self):
        for header in [b"X-Big: " + b"a" * 9000, b"X-Many: b\r\n" * 2000]:
            s = socket.create_connection(("127.0.0.1", self.svc.port), timeout=5)
            s.sendall(b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\n" + header + b"\r\n\r\n")
            self.assertTrue(s.recv(65536).startswith(b"HTTP/1.1 431"))
            s.close()
        for method in ["POST", "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE", "CONNECT", "BREW"]:
            r, body = self.svc.get("/api/v1/pose", method=method)
            self.assertIn(r.status, (405, 400), method)
            if r.status == 405:
                self.assertEqual(r.getheader("Allow"), "GET, HEAD")
        for path in ["/../../../../etc/passwd", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/..%5c..%5cwindows",
                     "/assets/../../etc/shadow", "/\x00", "/api/v1/../../etc/passwd", "//etc/passwd"]:
            s = socket.create_connection(("127.0.0.1", self.svc.port), timeout=5)
            s.sendall(f"GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n".encode("latin-1"))
            out = s.recv(65536)
            s.close()
            status = int(re.match(rb"HTTP/1\.1 (\d{3})", out).group(1))
            self.assertIn(status, (400, 404), path)
            self.assertNotIn(b"root:", out)
        self.assert_serving()

    def test_pipelined_and_half_closed(self):
        s = socket.create_connection(("127.0.0.1", self.svc.port), timeout=5)
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n" * 20)
        s.shutdown(socket.SHUT_WR)  # half-closed: the answers must still come
        out = read_to_end(s)
        s.close()
        self.assertEqual(len(re.findall(rb"HTTP/1\.1 200 ", out)), 20)
        self.assert_serving()

    def test_thousand_keep_alive_and_hundred_streams_some_stalled(self):
        sel = selectors.DefaultSelector()
        before = rss_kb(self.svc.proc.pid)
        conns = []
        for _ in range(1000):
            s = socket.create_connection(("127.0.0.1", self.svc.port))
            s.setblocking(False)
            conns.append(s)
        streams, stalled = [], []
        for i in range(100):
            s = socket.socket()
            if i % 2:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            s.connect(("127.0.0.1", self.svc.port))
            s.sendall(b"GET /api/v1/stream?max_rate_hz=0 HTTP/1.1\r\nHost: x\r\n\r\n")
            (stalled if i % 2 else streams).append(s)
        for s in streams:
            s.setblocking(False)
            sel.register(s, selectors.EVENT_READ)
        # Three rounds of a request on every keep-alive connection.
        for _ in range(3):
            for s in conns:
                s.send(b"GET /api/v1/pose HTTP/1.1\r\nHost: x\r\n\r\n")
            pending = {s: b"" for s in conns}
            for s in conns:
                sel.register(s, selectors.EVENT_READ)
            deadline = time.time() + 30
            while pending and time.time() < deadline:
                for key, _ in sel.select(timeout=1):
                    s = key.fileobj
                    chunk = s.recv(1 << 16)
                    if s in pending:
                        pending[s] += chunk
                        m = re.search(rb"Content-Length: (\d+)\r\n\r\n", pending[s])
                        if m and len(pending[s]) - m.end() >= int(m.group(1)):
                            del pending[s]
                            sel.unregister(s)
                self.assert_serving()
            self.assertEqual(len(pending), 0, "keep-alive connections left unanswered")
        peak = rss_kb(self.svc.proc.pid, "VmHWM")
        status, pose = self.svc.json("/api/v1/pose")
        self.assertEqual(status, 200)
        r, metrics = self.svc.get("/metrics")
        print(f"peak RSS {peak / 1024:.1f} MB (before {before / 1024:.1f} MB) with 1000 keep-alive "
              f"connections and 100 streams", flush=True)
        self.assertLess(peak, 300 * 1024)
        for s in conns + streams + stalled:
            s.close()
        self.assertTrue(self.svc.wait_for(
            lambda: b"toolpose_stream_clients 0\n" in self.svc.get("/metrics")[1], timeout=30))


if __name__ == "__main__":
    unittest.main()
