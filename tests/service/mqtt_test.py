"""toolposed publishing to a real broker: a private mosquitto per test (its own config, a free
port, stopped by pid), read with mosquitto_sub. Retained topics for late subscribers, poses equal
to the API's, the rate, the broker going away and coming back, SIGKILL and the will, a slow
subscriber, refused credentials, TLS with a CA made here by openssl, and a fleet of three."""
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import unittest

from harness import Service, data, free_port, wait_until

CIRCLE = data("examples/recordings/circle.log")




class Broker:
    """mosquitto on 127.0.0.1:PORT with a config of our own."""

    def __init__(self, port=None, extra="", anonymous=True):
        self.dir = tempfile.mkdtemp(prefix="toolpose-mqtt-")
        os.chmod(self.dir, 0o755)  # mosquitto started as root reads as the user mosquitto
        self.port = port or free_port()
        self.extra = extra
        self.anonymous = anonymous
        self.proc = None
        self.start()

    def start(self):
        conf = os.path.join(self.dir, "mosquitto.conf")
        with open(conf, "w") as f:
            f.write(f"listener {self.port} 127.0.0.1\npersistence false\n"
                    f"allow_anonymous {'true' if self.anonymous else 'false'}\n{self.extra}\n"
                    # The defaults, and each subscription ("CLIENT QOS TOPIC"): what subscribed() reads.
                    "log_type error\nlog_type warning\nlog_type notice\nlog_type information\n"
                    "log_type subscribe\n")
        self.log = open(os.path.join(self.dir, "broker.log"), "ab")
        self.proc = subprocess.Popen(["mosquitto", "-c", conf], stdout=self.log, stderr=self.log)
        def listening():
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.2).close()
                return True
            except OSError:
                return False

        if wait_until(listening, 10):
            return
        raise RuntimeError("mosquitto did not start: " + open(os.path.join(self.dir, "broker.log")).read())

    def stop(self):
        if self.proc and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            self.proc.wait(timeout=10)
        self.log.close()

    def close(self):
        self.stop()
        shutil.rmtree(self.dir, ignore_errors=True)

    def sub(self, topic, count, timeout=10, *args):
        """mosquitto_sub for `count` messages: [(topic, retained, payload)]."""
        r = subprocess.run(["mosquitto_sub", "-h", "127.0.0.1", "-p", str(self.port), "-t", topic,
                            "-C", str(count), "-W", str(timeout), "-F", "%t\t%r\t%p", *args],
                           capture_output=True, text=True, timeout=timeout + 5)
        out = []
        for line in r.stdout.splitlines():
            t, retained, payload = line.split("\t", 2)
            out.append((t, retained == "1", payload))
        return out

    def subscriber(self, topic, *args):
        return Subscriber(self, topic, *args)

    def subscriptions(self, topic):
        """How many subscriptions to `topic` the broker has logged."""
        with open(os.path.join(self.dir, "broker.log"), errors="replace") as f:
            return sum(1 for line in f if line.rstrip("\n").endswith(" " + topic))

    def wait_subscribed(self, topic, before, timeout=10):
        """Waits until the broker logs a subscription to `topic` beyond the `before` it had."""
        if not wait_until(lambda: self.subscriptions(topic) > before, timeout, every=0.02):
            raise AssertionError(f"no subscription to {topic} within {timeout} s")


class Subscriber:
    """A mosquitto_sub running in the background, writing to a file (a pipe nobody reads would
    fill up and make it a slow subscriber); line-buffered, so a terminated one loses no line."""

    def __init__(self, broker, topic, *args):
        self.file = tempfile.NamedTemporaryFile(prefix="toolpose-sub-", suffix=".txt")
        before = broker.subscriptions(topic)
        self.proc = subprocess.Popen(["stdbuf", "-oL", "mosquitto_sub", "-h", "127.0.0.1", "-p", str(broker.port),
                                      "-t", topic, "-F", "%t\t%r\t%p", *args], stdout=self.file)
        self.pid = self.proc.pid
        broker.wait_subscribed(topic, before)  # subscribed once the broker says so

    def lines(self):
        """What it has received so far."""
        with open(self.file.name) as f:
            return f.read().splitlines()

    def communicate(self, timeout=10):
        self.proc.wait(timeout=timeout)
        with open(self.file.name) as f:
            out = f.read()
        self.file.close()
        return out, None

    def terminate(self):
        self.proc.terminate()

    def kill(self):
        self.proc.kill()

    def wait(self):
        self.proc.wait()


def mqtt_health(svc):
    return svc.json("/healthz")[1].get("mqtt", {})


def metric(svc, name):
    r, body = svc.get("/metrics")
    total = 0.0
    found = False
    for line in body.decode().splitlines():
        if line.startswith(name + " ") or line.startswith(name + "{"):
            total += float(line.rsplit(" ", 1)[1])
            found = True
    if not found:
        raise KeyError(name)
    return total


class Publishing(unittest.TestCase):
    def setUp(self):
        self.broker = Broker()
        self.url = f"mqtt://127.0.0.1:{self.broker.port}"

    def retained(self, topic):
        """The message retained on `topic` now, parsed; None when there is none."""
        got = self.broker.sub(topic, 1, 2)
        return json.loads(got[0][2]) if got else None

    def tearDown(self):
        self.broker.close()

    def test_retained_topics_reach_a_late_subscriber(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", self.url)
        try:
            self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected"))
            self.assertEqual(mqtt_health(svc)["broker"], self.url)
            # Retained health follows a change of status within a second.
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
            self.assertTrue(svc.wait_for(
                lambda: (self.retained("toolpose/mill-turn-xyc/health") or {}).get("status") == "ok"))
            got = {t: (r, p) for t, r, p in self.broker.sub("toolpose/mill-turn-xyc/+", 3, 5,
                                                               "-T", "toolpose/mill-turn-xyc/pose")}
            self.assertEqual(set(got), {"toolpose/mill-turn-xyc/status", "toolpose/mill-turn-xyc/machine",
                                        "toolpose/mill-turn-xyc/health"})
            self.assertTrue(all(r for r, _ in got.values()))
            status = json.loads(got["toolpose/mill-turn-xyc/status"][1])
            self.assertEqual(status["state"], "online")
            self.assertTrue(status["time"].endswith("Z"))
            self.assertEqual(json.loads(got["toolpose/mill-turn-xyc/machine"][1]), svc.json("/api/v1/machine")[1])
            health = json.loads(got["toolpose/mill-turn-xyc/health"][1])
            self.assertEqual(health["status"], "ok")
            self.assertEqual(health["mqtt"]["state"], "connected")
        finally:
            self.assertEqual(svc.stop(), 0)
        # A clean stop says offline, retained.
        status = self.broker.sub("toolpose/mill-turn-xyc/status", 1, 5)
        self.assertEqual(json.loads(status[0][2]), {"state": "offline"})
        self.assertTrue(status[0][1])

    def test_every_pose_in_order_equal_to_the_api(self):
        sub = self.broker.subscriber("toolpose/mill-turn-xyc/pose")
        svc = Service("--replay", CIRCLE, "--rate", "2", "--mqtt", self.url, "--mqtt-rate-hz", "0",
                      "--mqtt-qos", "1")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["source"]["state"] == "finished", 20))
            total = int(metric(svc, "toolpose_poses_total"))
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_mqtt_messages_published_total") >= 3 + total - 2))
            # The subscriber has the last pose (QoS 1: it comes).
            self.assertTrue(svc.wait_for(
                lambda: any(json.loads(l.split("\t", 2)[2])["sequence"] == total for l in sub.lines()[-5:])))
        finally:
            sub.terminate()
            out, _ = sub.communicate(timeout=10)
        try:
            poses = [json.loads(line.split("\t", 2)[2]) for line in out.splitlines()]
            self.assertGreater(len(poses), 100)
            seqs = [p["sequence"] for p in poses]
            self.assertEqual(seqs, list(range(seqs[0], seqs[0] + len(seqs))))  # every one, in order
            self.assertEqual(seqs[-1], total)
            # Each equal to the API's object of that sequence.
            status, page = svc.json(f"/api/v1/poses?from={seqs[0]}&count={len(seqs)}")
            self.assertEqual(page["poses"], poses)
            self.assertEqual(metric(svc, "toolpose_mqtt_poses_dropped_total"), 0)
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_poses_at_the_set_rate_newest_wins(self):
        sub = self.broker.subscriber("toolpose/mill-turn-xyc/pose")
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", self.url, "--mqtt-rate-hz", "5")
        try:
            time.sleep(3.2)  # the window the rate is counted over, not a wait for a condition
        finally:
            sub.terminate()
            out, _ = sub.communicate(timeout=10)
        try:
            poses = [json.loads(line.split("\t", 2)[2]) for line in out.splitlines()]
            self.assertGreaterEqual(len(poses), 10)
            self.assertLessEqual(len(poses), 18)
            seqs = [p["sequence"] for p in poses]
            self.assertEqual(seqs, sorted(seqs))
            self.assertGreater(min(b - a for a, b in zip(seqs, seqs[1:])), 1)  # decimated
            self.assertGreater(metric(svc, "toolpose_mqtt_poses_decimated_total"), 0)
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_the_broker_goes_away_and_comes_back(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", self.url)
        try:
            self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected"))
            self.broker.stop()
            self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") != "connected"))
            status, h = svc.json("/healthz")
            self.assertEqual((status, h["status"]), (200, "degraded"))
            before = metric(svc, "toolpose_poses_total")
            # The data path goes on, and the poses the broker cannot take are counted.
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") > before and
                                         metric(svc, "toolpose_mqtt_poses_dropped_total") > 0))
            # Meanwhile a subscriber would see nothing; the broker comes back on the same port.
            self.broker.start()
            self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected", timeout=40))
            self.assertGreaterEqual(metric(svc, "toolpose_mqtt_reconnects_total"), 1)
            self.assertTrue(svc.wait_for(
                lambda: (self.retained("toolpose/mill-turn-xyc/status") or {}).get("state") == "online"))
            self.assertEqual(len(self.broker.sub("toolpose/mill-turn-xyc/machine", 1, 5)), 1)
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertIn("MQTT: connection to " + self.url + " lost", svc.proc_stderr)

    def test_sigkill_leaves_the_offline_will(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", self.url, "--mqtt-topic", "shop/m7")
        self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected"))
        self.assertTrue(wait_until(lambda: (self.retained("shop/m7/status") or {}).get("state") == "online"))
        svc.proc.kill()
        svc.proc.wait(timeout=10)
        # The broker notices the dead connection (its socket closed) and publishes the will.
        self.assertTrue(wait_until(lambda: (self.retained("shop/m7/status") or {}).get("state") == "offline"))

    def test_a_slow_subscriber_does_not_slow_the_service(self):
        slow = self.broker.subscriber("toolpose/#")
        os.kill(slow.pid, signal.SIGSTOP)  # reads nothing from now on
        try:
            svc = Service("--replay", CIRCLE, "--rate", "0", "--loop", "--mqtt", self.url, "--mqtt-rate-hz", "0")
            try:
                self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") > 50000, timeout=30))
                self.assertEqual(svc.json("/healthz")[1]["mqtt"]["state"], "connected")
                # The publisher goes on (on a loaded machine it may trail a full-speed replay, so
                # it is given time rather than a share of the poses).
                self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_mqtt_messages_published_total") > 1000,
                                             timeout=30))
            finally:
                self.assertEqual(svc.stop(), 0)
        finally:
            os.kill(slow.pid, signal.SIGCONT)
            slow.kill()
            slow.wait()


class Security(unittest.TestCase):
    def test_refused_credentials_are_logged_retried_and_the_password_never_shown(self):
        tmp = tempfile.mkdtemp(prefix="toolpose-mqtt-auth-")
        os.chmod(tmp, 0o755)  # mosquitto started as root reads as the user mosquitto
        passwords = os.path.join(tmp, "passwords")
        subprocess.run(["mosquitto_passwd", "-b", "-c", passwords, "toolpose", "right-secret"], check=True)
        os.chmod(passwords, 0o644)
        broker = Broker(extra=f"password_file {passwords}\n", anonymous=False)
        wrong = os.path.join(tmp, "wrong")
        with open(wrong, "w") as f:
            f.write("wrong-secret-4711\n")
        right = os.path.join(tmp, "right")
        with open(right, "w") as f:
            f.write("right-secret\n")
        url = f"mqtt://127.0.0.1:{broker.port}"
        try:
            svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", url,
                          "--mqtt-username", "toolpose", "--mqtt-password-file", wrong)
            try:
                self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_mqtt_reconnects_total") >= 2, timeout=10))
                self.assertNotEqual(mqtt_health(svc)["state"], "connected")
                self.assertEqual(svc.json("/healthz")[1]["status"], "degraded")
            finally:
                self.assertEqual(svc.stop(), 0)
            self.assertIn("refused the connection", svc.proc_stderr)
            self.assertEqual(svc.proc_stderr.count("refused the connection"), 1)  # said once
            self.assertNotIn("wrong-secret-4711", svc.proc_stderr)
            svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", url,
                          "--mqtt-username", "toolpose", "--mqtt-password-file", right)
            try:
                self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected"))
            finally:
                self.assertEqual(svc.stop(), 0)
            self.assertNotIn("right-secret", svc.proc_stderr)
        finally:
            broker.close()
            shutil.rmtree(tmp, ignore_errors=True)

    def test_tls_with_the_right_ca_and_refused_with_another(self):
        tmp = tempfile.mkdtemp(prefix="toolpose-mqtt-tls-")
        os.chmod(tmp, 0o755)  # mosquitto started as root reads as the user mosquitto

        def ssl(*args):
            subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=tmp)

        for ca in ("ca", "other-ca"):
            ssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", f"/CN=toolpose test {ca}",
                "-keyout", f"{ca}.key", "-out", f"{ca}.pem")
        ssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=localhost", "-keyout", "server.key",
            "-out", "server.csr")
        with open(os.path.join(tmp, "san.ext"), "w") as f:
            f.write("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        ssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
            "-days", "2", "-extfile", "san.ext", "-out", "server.pem")
        for f in os.listdir(tmp):
            os.chmod(os.path.join(tmp, f), 0o644)  # test keys, for the broker's user
        broker = Broker(extra=f"cafile {tmp}/ca.pem\ncertfile {tmp}/server.pem\nkeyfile {tmp}/server.key\n")
        url = f"mqtts://localhost:{broker.port}"
        try:
            svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", url, "--mqtt-ca", f"{tmp}/ca.pem")
            try:
                self.assertTrue(svc.wait_for(lambda: mqtt_health(svc).get("state") == "connected"))
                got = subprocess.run(["mosquitto_sub", "-h", "localhost", "-p", str(broker.port), "--cafile",
                                      f"{tmp}/ca.pem", "-t", "toolpose/mill-turn-xyc/status", "-C", "1", "-W", "5"],
                                     capture_output=True, text=True, timeout=10).stdout
                self.assertEqual(json.loads(got)["state"], "online")
            finally:
                self.assertEqual(svc.stop(), 0)
            svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--mqtt", url, "--mqtt-ca", f"{tmp}/other-ca.pem")
            try:
                self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_mqtt_reconnects_total") >= 1, timeout=10))
                self.assertNotEqual(mqtt_health(svc)["state"], "connected")
            finally:
                self.assertEqual(svc.stop(), 0)
            self.assertIn("MQTT: cannot connect to " + url, svc.proc_stderr)  # the reason, said
        finally:
            broker.close()
            shutil.rmtree(tmp, ignore_errors=True)


class Fleet(unittest.TestCase):
    def test_three_machines_one_broker(self):
        broker = Broker()
        url = f"mqtt://127.0.0.1:{broker.port}"
        machines = [None, data("examples/machines/mill-turn-xyzbc.json"), data("examples/machines/arm-6r-dh.json")]
        logs = [CIRCLE, data("examples/recordings/mill-turn-xyzbc-sweep.log"), data("examples/recordings/arm-6r-sweep.log")]
        services = []
        try:
            sub = broker.subscriber("toolpose/+/pose")
            for machine, log in zip(machines, logs):
                args = ["--replay", log, "--rate", "1", "--loop", "--mqtt", url]
                if machine:
                    args += ["--machine", machine]
                services.append(Service(*args))
            # Until a pose of each machine has come (three topics), not for a time.
            self.assertTrue(wait_until(lambda: len({l.split("\t", 1)[0] for l in sub.lines()}) >= 3, 20))
            sub.terminate()
            out, _ = sub.communicate(timeout=10)
            topics = {line.split("\t", 1)[0] for line in out.splitlines()}
            names = {json.loads(line.split("\t", 2)[2])["machine"] for line in out.splitlines()}
            self.assertEqual(topics, {f"toolpose/{n}/pose" for n in names})
            self.assertEqual(len(names), 3)
        finally:
            for s in services:
                self.assertEqual(s.stop(), 0)
            broker.close()


if __name__ == "__main__":
    unittest.main()
