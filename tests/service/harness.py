"""Helpers for the service tests: start a real toolposed on 127.0.0.1 port 0, talk HTTP to it."""
import http.client
import json
import os
import re
import select
import signal
import socket
import subprocess
import time

TOOLPOSED = os.environ["TOOLPOSED"]
TOOLPOSE = os.environ["TOOLPOSE"]
SOURCE_DIR = os.environ["TOOLPOSE_SOURCE_DIR"]


def free_port():
    """A TCP port on 127.0.0.1 that was free a moment ago (for a server started next)."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def data(name):
    return os.path.join(SOURCE_DIR, name)


def wait_until(predicate, timeout=10, every=0.05):
    """True once predicate() is, False when `timeout` seconds pass first: the one poll the tests
    use to wait for something to happen (a metric, a file, a broker's message)."""
    deadline = time.time() + timeout
    while True:
        if predicate():
            return True
        if time.time() >= deadline:
            return False
        time.sleep(every)


def unsent_bytes(local_port, remote_port):
    """What a TCP socket of this host (local_port to remote_port) holds that its peer has not
    taken (the tx_queue of /proc/net/tcp): on loopback it stays above zero only while the peer's
    window is shut, i.e. once a peer that does not read has filled its buffers."""
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(name) as f:
            next(f)
            for line in f:
                fields = line.split()
                local, remote = fields[1].rsplit(":", 1)[1], fields[2].rsplit(":", 1)[1]
                if int(local, 16) == local_port and int(remote, 16) == remote_port:
                    return int(fields[4].split(":")[0], 16)
    return 0


class Service:
    """A toolposed process; reads its `listening on` line to learn its port."""

    def __init__(self, *args, timeout=10, tls=None, stdin=None):
        """`tls`: an ssl.SSLContext for a service started with --tls-cert (its line says https).
        `stdin`: its standard input (a descriptor, or subprocess.PIPE: then proc.stdin), for
        --replay -."""
        self.tls = tls
        self.proc = subprocess.Popen([TOOLPOSED, "--listen", "127.0.0.1:0", *args], stdin=stdin,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        deadline = time.time() + timeout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.time()
            if left <= 0 or not select.select([self.proc.stdout], [], [], left)[0]:
                self.proc.kill()
                raise RuntimeError("toolposed did not report listening: " + self.proc.stderr.read().decode())
            ch = os.read(self.proc.stdout.fileno(), 1)
            if not ch:
                raise RuntimeError("toolposed exited: " + self.proc.stderr.read().decode())
            line += ch
        text = line.decode().strip()
        prefix = f"toolposed: listening on {'https' if tls else 'http'}://127.0.0.1:"
        assert text.startswith(prefix), text
        self.port = int(text[len(prefix):])

    def conn(self, timeout=10):
        if self.tls:
            return http.client.HTTPSConnection("127.0.0.1", self.port, timeout=timeout, context=self.tls)
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)

    def get(self, path, method="GET", headers=None):
        c = self.conn()
        c.request(method, path, headers=headers or {})
        r = c.getresponse()
        body = r.read()
        c.close()
        return r, body

    def json(self, path):
        r, body = self.get(path)
        return r.status, json.loads(body)

    def wait_for(self, predicate, timeout=10):
        return wait_until(predicate, timeout)

    def stop(self, sig=signal.SIGTERM, timeout=10):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        self.proc_stderr = self.proc.stderr.read().decode(errors="replace")  # the log, for tests
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            if f and not f.closed:
                f.close()
        return code


def _complete(out):
    """True when `out` holds one whole response with a Content-Length body."""
    if b"\r\n\r\n" not in out:
        return False
    head, body = out.split(b"\r\n\r\n", 1)
    m = re.search(rb"Content-Length: (\d+)", head)
    return m is not None and len(body) >= int(m.group(1))


def toolposed_fails(*args, timeout=20):
    """A toolposed that is expected to stop at its start (a usage or file error): its result."""
    return subprocess.run([TOOLPOSED, "--listen", "127.0.0.1:0", *args], capture_output=True, text=True,
                          timeout=timeout)


def read_to_end(sock):
    """Everything a socket (plain or TLS) delivers until the peer closes."""
    out = b""
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            return out
        out += chunk


def raw_request(port, data_bytes, timeout=5, one_response=False):
    """Sends raw bytes, returns what came back: until close or timeout, or with `one_response`
    as soon as one whole response has arrived (for connections kept alive)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.sendall(data_bytes)
    out = b""
    try:
        while not (one_response and _complete(out)):
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
    except socket.timeout:
        pass
    s.close()
    return out


def replay_jsonl(path, *args):
    out = subprocess.run([TOOLPOSE, "replay", path, *args], check=True, capture_output=True).stdout
    return [json.loads(line) for line in out.decode().splitlines()]
