"""HTTPS on toolposed's port (docs/interface.md, "HTTPS"), against a real toolposed, with
certificates the test makes with openssl: the versions and ciphers offered, session resumption,
expired and wrongly named certificates and a CA the client does not trust, mutual TLS, the reload
on SIGHUP (a bad new pair keeps the old), plain HTTP on the TLS port. Clients: Python's ssl and
curl."""
import json
import os
import shutil
import signal
import socket
import ssl
import subprocess
import tempfile
import time
import unittest
import warnings

from harness import Service, data, read_to_end, toolposed_fails

CIRCLE = data("examples/recordings/circle.log")


def openssl(*args, cwd):
    r = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("openssl " + " ".join(args) + ": " + r.stderr)
    return r.stdout


class Pki:
    """A CA and certificates made in a temp folder, the way docs/security.md tells users to.

    `openssl ca` (with its small database) is what lets a certificate have dates in the past."""

    CONFIG = """
[ca]
default_ca = toolpose_ca
[toolpose_ca]
dir = {dir}/{name}
database = $dir/index.txt
new_certs_dir = $dir
serial = $dir/serial
default_md = sha256
policy = any
copy_extensions = copy
unique_subject = no
[any]
commonName = supplied
[server]
basicConstraints = CA:FALSE
keyUsage = digitalSignature
extendedKeyUsage = serverAuth
[client]
basicConstraints = CA:FALSE
keyUsage = digitalSignature
extendedKeyUsage = clientAuth
"""

    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="toolpose-tls-")
        self.ca = self.make_ca("ca")
        self.other_ca = self.make_ca("other-ca")

    def path(self, name):
        return os.path.join(self.dir, name)

    def make_ca(self, name):
        os.makedirs(self.path(name))
        open(self.path(f"{name}/index.txt"), "w").close()
        with open(self.path(f"{name}/serial"), "w") as f:
            f.write("1000\n")
        with open(self.path(f"{name}.cnf"), "w") as f:
            f.write(self.CONFIG.format(dir=self.dir, name=name))
        openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "2", "-subj", f"/CN=toolpose test {name}",
                cwd=self.dir)
        return name

    def issue(self, name, ca="ca", kind="server", hosts=("localhost", "127.0.0.1"), start=None, end=None, days=2):
        """A key and a certificate signed by `ca`; `start`/`end` as YYYYMMDDHHMMSSZ."""
        san = ",".join(("IP:" if h[0].isdigit() else "DNS:") + h for h in hosts)
        openssl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", f"{name}.key",
                "-out", f"{name}.csr", "-subj", f"/CN={name}", "-addext", f"subjectAltName={san}", cwd=self.dir)
        dates = ["-startdate", start, "-enddate", end] if start else ["-days", str(days)]
        openssl("ca", "-batch", "-config", f"{ca}.cnf", "-extensions", kind, "-in", f"{name}.csr", "-out",
                f"{name}.pem", "-notext", *dates, "-keyfile", f"{ca}.key", "-cert", f"{ca}.pem", cwd=self.dir)
        os.chmod(self.path(f"{name}.key"), 0o600)
        return self.path(f"{name}.pem"), self.path(f"{name}.key")

    def client_context(self, ca="ca", cert=None):
        ctx = ssl.create_default_context(cafile=self.path(f"{ca}.pem"))
        if cert:
            ctx.load_cert_chain(self.path(f"{cert}.pem"), self.path(f"{cert}.key"))
        return ctx

    def close(self):
        shutil.rmtree(self.dir)


def get(ctx, port, path="/healthz", host="127.0.0.1"):
    """One HTTPS GET with Python's ssl: (status, headers text, body, the TLS socket's facts)."""
    raw = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        s = ctx.wrap_socket(raw, server_hostname=host)
    except BaseException:
        raw.close()
        raise
    try:
        # The session's facts as the handshake left them: read after the peer's close, the
        # session may already be torn down (Python then says "handshake not done yet").
        facts = {"version": s.version(), "cipher": s.cipher()[0], "serial": s.getpeercert()["serialNumber"]}
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
        out = read_to_end(s)
    finally:
        s.close()
    head, body = out.split(b"\r\n\r\n", 1)
    return int(head.split()[1]), head.decode(), body, facts


def curl(*args):
    return subprocess.run(["curl", "-sS", "--max-time", "10", *args], capture_output=True, text=True)


class Https(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.pki = Pki()
        cls.cert, cls.key = cls.pki.issue("server")
        cls.svc = Service("--replay", CIRCLE, "--rate", "0", "--tls-cert", cls.cert, "--tls-key", cls.key,
                          tls=cls.pki.client_context())

    @classmethod
    def tearDownClass(cls):
        cls.svc.stop()
        cls.pki.close()

    def failures(self):
        r, body = self.svc.get("/metrics")
        line = [l for l in body.decode().splitlines() if l.startswith("toolpose_tls_handshake_failures_total ")]
        return int(line[0].split()[1])

    def test_the_api_over_tls_1_3_and_1_2(self):
        for version in (ssl.TLSVersion.TLSv1_3, ssl.TLSVersion.TLSv1_2):
            ctx = self.pki.client_context()
            ctx.minimum_version = ctx.maximum_version = version
            status, _, body, facts = get(ctx, self.svc.port, "/api/v1/pose")
            self.assertEqual(status, 200)
            self.assertIn("position", json.loads(body))
            self.assertEqual(facts["version"], {ssl.TLSVersion.TLSv1_3: "TLSv1.3", ssl.TLSVersion.TLSv1_2: "TLSv1.2"}[version])

    def test_tls_1_1_and_1_0_are_refused(self):
        before = self.failures()
        for version in (ssl.TLSVersion.TLSv1_1, ssl.TLSVersion.TLSv1):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
                ctx.check_hostname = False
                ctx.verify_mode = ssl.CERT_NONE
                ctx.minimum_version = ssl.TLSVersion.TLSv1
                ctx.maximum_version = version
            ctx.set_ciphers("ALL:@SECLEVEL=0")  # the client may offer them; the server must say no
            raw = socket.create_connection(("127.0.0.1", self.svc.port), timeout=10)
            with self.assertRaises(ssl.SSLError) as e:
                ctx.wrap_socket(raw)
            raw.close()
            self.assertIn("PROTOCOL_VERSION", str(e.exception))
        self.assertEqual(self.failures(), before + 2)

    def test_tls_1_2_ciphers_are_mozillas_intermediate_ones(self):
        # Accepted: AEAD with forward secrecy. Refused: CBC, RSA key exchange.
        for cipher in ("ECDHE-ECDSA-AES128-GCM-SHA256", "ECDHE-ECDSA-AES256-GCM-SHA384",
                       "ECDHE-ECDSA-CHACHA20-POLY1305"):
            ctx = self.pki.client_context()
            ctx.maximum_version = ssl.TLSVersion.TLSv1_2
            ctx.set_ciphers(cipher)
            self.assertEqual(get(ctx, self.svc.port)[3]["cipher"], cipher)
        for cipher in ("ECDHE-ECDSA-AES128-SHA", "ECDHE-ECDSA-AES256-SHA384", "ECDHE-ECDSA-AES128-SHA256"):
            ctx = self.pki.client_context()
            ctx.maximum_version = ssl.TLSVersion.TLSv1_2
            ctx.set_ciphers(cipher + ":@SECLEVEL=0")
            with self.assertRaises(ssl.SSLError, msg=cipher):
                get(ctx, self.svc.port)

    def test_sessions_resume(self):
        for version in (ssl.TLSVersion.TLSv1_3, ssl.TLSVersion.TLSv1_2):
            ctx = self.pki.client_context()
            ctx.maximum_version = version
            first = ctx.wrap_socket(socket.create_connection(("127.0.0.1", self.svc.port)), server_hostname="localhost")
            first.sendall(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
            read_to_end(first)  # TLS 1.3 tickets come after the handshake
            session = first.session
            first.close()
            self.assertFalse(first.session_reused)
            second = ctx.wrap_socket(socket.create_connection(("127.0.0.1", self.svc.port)), server_hostname="localhost",
                                     session=session)
            self.assertTrue(second.session_reused, version)
            second.close()

    def test_curl_checks_the_certificate_and_host_name(self):
        ok = curl("--cacert", self.pki.path("ca.pem"), f"https://localhost:{self.svc.port}/healthz")
        self.assertEqual(ok.returncode, 0, ok.stderr)
        self.assertIn(json.loads(ok.stdout)["status"], ("ok", "degraded"))  # the replay has ended
        # A CA curl does not know: 60, the certificate problem.
        untrusted = curl("--cacert", self.pki.path("other-ca.pem"), f"https://localhost:{self.svc.port}/healthz")
        self.assertEqual(untrusted.returncode, 60, untrusted.stderr)
        # A name the certificate does not carry.
        wrong = curl("--cacert", self.pki.path("ca.pem"), "--resolve", f"machine7.plant.example:{self.svc.port}:127.0.0.1",
                     f"https://machine7.plant.example:{self.svc.port}/healthz")
        self.assertEqual(wrong.returncode, 60, wrong.stderr)
        self.assertIn("machine7.plant.example", wrong.stderr)

    def test_python_refuses_a_wrong_ca_and_a_wrong_name(self):
        with self.assertRaises(ssl.SSLCertVerificationError) as e:
            get(self.pki.client_context("other-ca"), self.svc.port)
        self.assertIn("unable to get local issuer certificate", str(e.exception))
        with self.assertRaises(ssl.SSLCertVerificationError) as e:
            get(self.pki.client_context(), self.svc.port, host="machine7.plant.example")
        self.assertIn("Hostname mismatch", str(e.exception))

    def test_plain_http_on_the_tls_port_is_told_to_use_https(self):
        before = self.failures()
        r = curl("-i", f"http://127.0.0.1:{self.svc.port}/healthz")
        self.assertIn("HTTP/1.1 400 Bad Request", r.stdout)
        body = json.loads(r.stdout.split("\n\n", 1)[1])  # text mode: \r\n read as \n
        self.assertEqual(body["error"]["message"], "this port speaks HTTPS: use https:// instead of http://")
        self.assertEqual(self.failures(), before + 1)

    def test_the_event_stream_over_tls(self):
        c = self.svc.conn()
        c.request("GET", "/api/v1/stream?from=1")
        r = c.getresponse()
        self.assertEqual(r.status, 200)
        self.assertEqual(r.getheader("Content-Type"), "text/event-stream")
        lines = [r.fp.readline() for _ in range(3)]
        self.assertEqual(lines[0], b"id: 1\n")
        self.assertEqual(lines[1], b"event: pose\n")
        self.assertEqual(json.loads(lines[2][len(b"data: "):])["sequence"], 1)
        c.close()


class Expired(unittest.TestCase):
    def test_an_expired_certificate_loads_with_a_warning_and_clients_refuse_it(self):
        pki = Pki()
        cert, key = pki.issue("expired", start="20200101000000Z", end="20200201000000Z")
        svc = Service("--replay", CIRCLE, "--rate", "0", "--tls-cert", cert, "--tls-key", key, tls=pki.client_context())
        try:
            with self.assertRaises(ssl.SSLCertVerificationError) as e:
                get(pki.client_context(), svc.port)
            self.assertIn("certificate has expired", str(e.exception))
            r = curl("--cacert", pki.path("ca.pem"), f"https://localhost:{svc.port}/healthz")
            self.assertEqual(r.returncode, 60, r.stderr)
            self.assertIn("expired", r.stderr)
        finally:
            svc.stop()
        self.assertIn("(EXPIRED: clients will refuse it)", svc.proc_stderr)
        pki.close()


class MutualTls(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.pki = Pki()
        cert, key = cls.pki.issue("server")
        cls.pki.issue("hmi", kind="client", hosts=("hmi.plant.example",))
        cls.pki.issue("stranger", ca="other-ca", kind="client", hosts=("stranger.example",))
        cls.pki.issue("old-hmi", kind="client", hosts=("hmi.plant.example",),
                      start="20200101000000Z", end="20200201000000Z")
        cls.svc = Service("--replay", CIRCLE, "--rate", "0", "--tls-cert", cert, "--tls-key", key,
                          "--tls-client-ca", cls.pki.path("ca.pem"), tls=cls.pki.client_context(cert="hmi"))

    @classmethod
    def tearDownClass(cls):
        cls.svc.stop()
        cls.pki.close()

    def refused(self, ctx):
        # TLS 1.3: the client's handshake ends before the server has checked its certificate, so
        # the alert comes with the first read.
        with self.assertRaises((ssl.SSLError, ConnectionResetError, BrokenPipeError)) as e:
            get(ctx, self.svc.port)
        return str(e.exception)

    def test_a_client_certificate_from_the_ca_is_let_in(self):
        status, _, body, _ = get(self.pki.client_context(cert="hmi"), self.svc.port)
        self.assertEqual(status, 200)
        r = curl("--cacert", self.pki.path("ca.pem"), "--cert", self.pki.path("hmi.pem"), "--key", self.pki.path("hmi.key"),
                 f"https://localhost:{self.svc.port}/api/v1/pose")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("position", json.loads(r.stdout))

    def test_no_client_certificate_fails_the_handshake(self):
        self.assertIn("CERTIFICATE_REQUIRED", self.refused(self.pki.client_context()))
        r = curl("--cacert", self.pki.path("ca.pem"), f"https://localhost:{self.svc.port}/healthz")
        self.assertNotEqual(r.returncode, 0)
        self.assertEqual(r.stdout, "")

    def test_a_certificate_from_another_ca_or_expired_fails(self):
        self.assertIn("UNKNOWN_CA", self.refused(self.pki.client_context(cert="stranger")))
        self.assertIn("CERTIFICATE_EXPIRED", self.refused(self.pki.client_context(cert="old-hmi")))

    def test_the_server_names_the_ca_it_wants(self):
        out = subprocess.run(["openssl", "s_client", "-connect", f"127.0.0.1:{self.svc.port}", "-tls1_2"],
                             input="", capture_output=True, text=True, timeout=20).stdout
        self.assertIn("Acceptable client certificate CA names\nCN = toolpose test ca\n", out)


class Reload(unittest.TestCase):
    def hangup(self, svc):
        """SIGHUP, and back once the service has handled it (toolpose_sighups_total)."""
        def sighups():
            body = svc.get("/metrics")[1].decode()
            return int(next(l for l in body.splitlines() if l.startswith("toolpose_sighups_total ")).split()[1])
        before = sighups()
        svc.proc.send_signal(signal.SIGHUP)
        self.assertTrue(svc.wait_for(lambda: sighups() > before))

    def test_sighup_loads_the_new_pair_and_a_bad_one_keeps_the_old(self):
        pki = Pki()
        cert, key = pki.issue("first")
        live_cert, live_key = pki.path("live.pem"), pki.path("live.key")
        shutil.copy(cert, live_cert)
        shutil.copy(key, live_key)
        svc = Service("--replay", CIRCLE, "--rate", "0", "--tls-cert", live_cert, "--tls-key", live_key,
                      tls=pki.client_context())
        try:
            ctx = pki.client_context()
            first_serial = get(ctx, svc.port)[3]["serial"]
            kept = svc.conn()  # a connection of the old pair, kept alive over the reload
            kept.request("GET", "/healthz")
            kept.getresponse().read()

            cert2, key2 = pki.issue("second")
            shutil.copy(cert2, live_cert)
            shutil.copy(key2, live_key)
            svc.proc.send_signal(signal.SIGHUP)
            self.assertTrue(svc.wait_for(lambda: get(ctx, svc.port)[3]["serial"] != first_serial))
            second_serial = get(ctx, svc.port)[3]["serial"]
            kept.request("GET", "/healthz")
            self.assertEqual(kept.getresponse().status, 200)
            kept.close()

            # A key that is not the certificate's, then a file that is no PEM: both keep the second.
            cert3, key3 = pki.issue("third")
            shutil.copy(cert3, live_cert)
            self.hangup(svc)
            self.assertEqual(get(ctx, svc.port)[3]["serial"], second_serial)
            with open(live_cert, "w") as f:
                f.write("not a certificate\n")
            self.hangup(svc)
            self.assertEqual(get(ctx, svc.port)[3]["serial"], second_serial)
            self.assertIsNone(svc.proc.poll())
        finally:
            code = svc.stop()
        self.assertEqual(code, 0)
        log = svc.proc_stderr
        self.assertIn("TLS: reloaded " + live_cert + ": /CN=second", log)
        self.assertIn(f"TLS: reload failed, keeping the certificate in use: --tls-key {live_key} does not belong to "
                      f"the certificate in {live_cert}", log)
        self.assertIn(f"TLS: reload failed, keeping the certificate in use: --tls-cert {live_cert}: not a PEM "
                      "certificate chain", log)
        pki.close()

    def test_without_tls_sighup_changes_nothing(self):
        svc = Service("--replay", CIRCLE, "--rate", "0")
        self.hangup(svc)
        self.assertEqual(svc.get("/healthz")[0].status, 200)
        self.assertEqual(svc.stop(), 0)
        self.assertIn("SIGHUP: nothing to reload (no --tls-cert)", svc.proc_stderr)


class StartErrors(unittest.TestCase):
    """A pair that does not load stops the start with exit 1, naming the file and the reason."""

    def start(self, *args):
        return toolposed_fails("--replay", CIRCLE, *args)

    def test_each_bad_pair_is_named(self):
        pki = Pki()
        cert, key = pki.issue("server")
        other_cert, other_key = pki.issue("other")
        encrypted = pki.path("encrypted.key")
        openssl("ec", "-in", key, "-out", encrypted, "-aes256", "-passout", "pass:secret", cwd=pki.dir)
        cases = [
            (["--tls-cert", pki.path("missing.pem"), "--tls-key", key],
             f"--tls-cert {pki.path('missing.pem')}: No such file or directory"),
            (["--tls-cert", cert, "--tls-key", other_key],
             f"--tls-key {other_key} does not belong to the certificate in {cert}"),
            (["--tls-cert", key, "--tls-key", key], f"--tls-cert {key}: not a PEM certificate chain"),
            (["--tls-cert", cert, "--tls-key", encrypted], f"--tls-key {encrypted}: not an unencrypted PEM private key"),
            (["--tls-cert", cert, "--tls-key", key, "--tls-client-ca", key],
             f"--tls-client-ca {key}: "),
        ]
        for args, message in cases:
            r = self.start(*args)
            self.assertEqual(r.returncode, 1, (args, r.stderr))
            self.assertIn("toolposed: " + message, r.stderr)
        r = self.start("--tls-cert", cert)
        self.assertEqual(r.returncode, 2)
        self.assertIn("--tls-cert requires --tls-key", r.stderr)
        pki.close()


if __name__ == "__main__":
    unittest.main()
