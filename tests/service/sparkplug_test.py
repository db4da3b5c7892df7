"""toolposed as a Sparkplug B edge node (docs/interface.md, "Sparkplug B") on a real mosquitto, with
Eclipse Tahu's own codec (npm sparkplug-payload, tests/node/sparkplug_oracle.js) decoding every
message a subscriber receives and encoding the commands the test sends: births and their metrics,
seq across its wrap, DDATA against /api/v1/poses by Pose/Sequence, a stale axis as is_null,
rebirth on NCMD and DCMD, the will after SIGKILL, a broker restart (a new bdSeq), the primary host
going offline and online, and the clean stop."""
import json
import os
import signal
import subprocess
import tempfile
import time
import unittest

from harness import SOURCE_DIR, Service, data, toolposed_fails, wait_until
from mqtt_test import Broker, metric

CIRCLE = data("examples/recordings/circle.log")
ORACLE = os.path.join(SOURCE_DIR, "tests", "node", "sparkplug_oracle.js")
GROUP = "Plant1"
NODE = "edge7"
DEVICE = "mill-turn-xyc"


def decode(lines):
    """Tahu's decoding of `TOPIC HEX` lines: [(topic, payload dict)]."""
    r = subprocess.run(["node", ORACLE, "decode"], input=lines, capture_output=True, text=True, timeout=60,
                       check=True)
    out = []
    for line in r.stdout.splitlines():
        m = json.loads(line)
        if "error" in m:
            raise AssertionError(f"Tahu cannot decode a message on {m['topic']}: {m['error']}")
        out.append((m["topic"], m["payload"]))
    return out


def encode(payload):
    r = subprocess.run(["node", ORACLE, "encode", json.dumps(payload)], capture_output=True, text=True,
                       timeout=30, check=True)
    return bytes.fromhex(r.stdout.strip())


def labelled(svc, name, value, label="result"):
    """The value of one labelled series of a counter in /metrics (0 when it is not there)."""
    want = f'{name}{{{label}="{value}"}} '
    for line in svc.get("/metrics")[1].decode().splitlines():
        if line.startswith(want):
            return float(line.rsplit(" ", 1)[1])
    return 0.0


class Recorder:
    """mosquitto_sub on spBv1.0/# writing `TOPIC HEX` lines to a file; decoded by Tahu on read."""

    def __init__(self, broker, topic="spBv1.0/#"):
        self.file = tempfile.NamedTemporaryFile(prefix="toolpose-spb-", suffix=".txt")
        before = broker.subscriptions(topic)
        self.proc = subprocess.Popen(["stdbuf", "-oL", "mosquitto_sub", "-h", "127.0.0.1", "-p", str(broker.port),
                                      "-t", topic, "-F", "%t %x", "-q", "1"], stdout=self.file)
        broker.wait_subscribed(topic, before)  # subscribed before the node starts

    def messages(self):
        """What the node sent: the commands and STATE the test publishes are left out."""
        with open(self.file.name) as f:
            lines = [l for l in f.read().splitlines()
                     if l.strip() and l.split("/")[1] != "STATE" and l.split("/")[2] not in ("NCMD", "DCMD")]
        return decode("\n".join(lines) + "\n") if lines else []

    def wait_for(self, predicate, timeout=15):
        last = []

        def met():
            last[:] = [self.messages()]
            return predicate(last[0])
        if wait_until(met, timeout, every=0.2):
            return last[0]
        raise AssertionError("timed out; got " + ", ".join(t.split("/")[2] for t, _ in self.messages()))

    def close(self):
        self.proc.terminate()
        self.proc.wait()
        self.file.close()


def kind(topic):
    return topic.split("/")[2]


def of(msgs, k):
    return [p for t, p in msgs if kind(t) == k]


def value(payload, name):
    for m in payload["metrics"]:
        if m.get("name") == name:
            return m["value"]
    raise KeyError(name)


def publish(broker, topic, payload, retain=False):
    args = ["mosquitto_pub", "-h", "127.0.0.1", "-p", str(broker.port), "-t", topic, "-q", "1"]
    if retain:
        args.append("-r")
    if isinstance(payload, bytes):
        with tempfile.NamedTemporaryFile() as f:
            f.write(payload)
            f.flush()
            subprocess.run(args + ["-f", f.name], check=True, timeout=10)
    else:
        subprocess.run(args + ["-m", payload], check=True, timeout=10)


class Node(unittest.TestCase):
    def setUp(self):
        self.broker = Broker()
        self.url = f"mqtt://127.0.0.1:{self.broker.port}"
        self.rec = Recorder(self.broker)

    def tearDown(self):
        self.rec.close()
        self.broker.close()

    def start(self, *args):
        return Service("--sparkplug", self.url, "--sparkplug-group", GROUP, "--sparkplug-node", NODE, *args)

    def test_births_name_every_metric_and_ddata_carries_the_poses(self):
        svc = self.start("--replay", CIRCLE, "--rate", "1", "--loop", "--sparkplug-rate-hz", "0")
        try:
            msgs = self.rec.wait_for(lambda m: len(of(m, "DDATA")) >= 50)
            health = svc.json("/healthz")[1]["sparkplug"]
            self.assertEqual(health["state"], "online")
            self.assertEqual(health["bdseq"], 0)
            poses = svc.json("/api/v1/poses?last=10000")[1]["poses"]
        finally:
            svc.stop()
        topics = [t for t, _ in msgs]
        self.assertEqual(topics[0], f"spBv1.0/{GROUP}/NBIRTH/{NODE}")
        self.assertEqual(topics[1], f"spBv1.0/{GROUP}/DBIRTH/{NODE}/{DEVICE}")
        nbirth, dbirth = msgs[0][1], msgs[1][1]
        self.assertEqual(nbirth["seq"], "0")
        self.assertEqual({m["name"]: (m["type"], m["value"]) for m in nbirth["metrics"]}["bdSeq"], ("Int64", "0"))
        self.assertEqual(value(nbirth, "Node Control/Rebirth"), False)
        self.assertTrue(value(nbirth, "Properties/Version").startswith("toolposed "))
        self.assertEqual(dbirth["seq"], "1")
        names = {m["name"]: m for m in dbirth["metrics"]}
        expected = {
            "Axes/X/Position": ("Double", "mm"), "Axes/Y/Position": ("Double", "mm"),
            "Axes/C/Position": ("Double", "deg"), "Axes/X/Stale": ("Boolean", None),
            "Tool/Position/X": ("Double", "mm"), "Tool/Position/Y": ("Double", "mm"), "Tool/Position/Z": ("Double", "mm"),
            "Tool/Orientation/A": ("Double", "deg"), "Tool/Orientation/B": ("Double", "deg"),
            "Tool/Orientation/C": ("Double", "deg"), "Tool/Feed": ("Double", "mm/min"),
            "Pose/Sequence": ("UInt64", None), "Pose/Valid": ("Boolean", None), "Pose/SkewNs": ("Int64", "ns"),
            "Source/State": ("String", None)}
        for name, (type_, unit) in expected.items():
            self.assertIn(name, names)
            self.assertEqual(names[name]["type"], type_, name)
            self.assertEqual(names[name].get("properties", {}).get("engUnit", {}).get("value"), unit, name)
        aliases = [int(m["alias"]) for m in dbirth["metrics"]]
        self.assertEqual(aliases, list(range(1, len(aliases) + 1)))
        by_alias = {int(m["alias"]): m["name"] for m in dbirth["metrics"]}
        # seq: one more per message of the session.
        seqs = [int(p["seq"]) for _, p in msgs if kind(_) != "NDEATH"]
        self.assertEqual(seqs[:len(seqs)], [i % 256 for i in range(len(seqs))])
        # DDATA: by alias without name, only what changed, each with the pose's time; the values are
        # the API's pose of that Pose/Sequence.
        by_seq = {p["sequence"]: p for p in poses}
        state = {m["name"]: m["value"] for m in dbirth["metrics"]}
        checked = 0
        for p in of(msgs, "DDATA"):
            for m in p["metrics"]:
                self.assertNotIn("name", m)
                state[by_alias[int(m["alias"])]] = m["value"]
            self.assertEqual(len({m["timestamp"] for m in p["metrics"]}), 1)
            seq = int(state["Pose/Sequence"])
            if seq not in by_seq:
                continue
            pose = by_seq[seq]
            self.assertEqual(int(p["metrics"][0]["timestamp"]), pose["timestamp_ns"] // 1000000)
            self.assertAlmostEqual(state["Axes/X/Position"], pose["joints"]["X"]["value"], places=12)
            self.assertAlmostEqual(state["Axes/C/Position"], pose["joints"]["C"]["value"], places=12)
            for i, c in enumerate("XYZ"):
                self.assertAlmostEqual(state[f"Tool/Position/{c}"], pose["position"][i], places=9)
            if pose["velocity"] is None:  # the first pose has no rate yet
                self.assertIsNone(state["Tool/Feed"])
            else:
                self.assertAlmostEqual(state["Tool/Feed"], pose["velocity"]["feed"], places=6)
            self.assertEqual(state["Pose/Valid"], pose["valid"])
            checked += 1
        self.assertGreater(checked, 40)

    def test_seq_wraps_from_255_to_0(self):
        # Looped at 4× real time (800 poses/s): poses keep coming after the node is online. A
        # single pass at full speed could end before the node had connected, and it publishes
        # only poses formed once it is (the race failed this test on a loaded machine).
        svc = self.start("--replay", CIRCLE, "--rate", "4", "--loop", "--sparkplug-rate-hz", "0")
        try:
            msgs = self.rec.wait_for(lambda m: len(of(m, "DDATA")) >= 600, timeout=30)
        finally:
            svc.stop()
        seqs = [int(p["seq"]) for t, p in msgs if kind(t) not in ("NDEATH",)]
        self.assertGreater(len(seqs), 600)
        self.assertEqual(seqs, [i % 256 for i in range(len(seqs))])
        self.assertIn(255, seqs)

    def test_rebirth_on_ncmd_and_dcmd(self):
        svc = self.start("--replay", CIRCLE, "--rate", "1", "--loop")
        try:
            self.rec.wait_for(lambda m: len(of(m, "DDATA")) >= 3)
            rebirth = encode({"timestamp": int(time.time() * 1000),
                              "metrics": [{"name": "Node Control/Rebirth", "type": "Boolean", "value": True}]})
            publish(self.broker, f"spBv1.0/{GROUP}/NCMD/{NODE}", rebirth)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NBIRTH")) >= 2 and len(of(m, "DBIRTH")) >= 2)
            publish(self.broker, f"spBv1.0/{GROUP}/DCMD/{NODE}/{DEVICE}", rebirth)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NBIRTH")) >= 3 and len(of(m, "DBIRTH")) >= 3)
            # A command that is not a rebirth, and bytes that are no payload: nothing.
            publish(self.broker, f"spBv1.0/{GROUP}/NCMD/{NODE}",
                    encode({"metrics": [{"name": "Node Control/Rebirth", "type": "Boolean", "value": False}]}))
            publish(self.broker, f"spBv1.0/{GROUP}/NCMD/{NODE}", b"\xff\xff\xff")
            self.assertTrue(svc.wait_for(lambda: labelled(svc, "toolpose_sparkplug_commands_total", "malformed") == 1))
            self.assertEqual(labelled(svc, "toolpose_sparkplug_commands_total", "ignored"), 1)
            self.assertEqual(metric(svc, "toolpose_sparkplug_rebirths_total"), 2)
            self.assertEqual(svc.json("/healthz")[1]["sparkplug"]["state"], "online")
        finally:
            svc.stop()
        self.assertIn("not a Sparkplug B payload (3 bytes), ignored", svc.proc_stderr)
        nbirths = of(msgs, "NBIRTH")
        self.assertEqual([p["seq"] for p in nbirths], ["0", "0", "0"])
        self.assertEqual({value(p, "bdSeq") for p in nbirths}, {"0"})  # the same session
        self.assertEqual(len(of(self.rec.messages(), "NBIRTH")), 3)

    def test_the_will_after_sigkill_and_a_new_bdseq_after_a_broker_restart(self):
        svc = self.start("--replay", CIRCLE, "--rate", "1", "--loop")
        try:
            self.rec.wait_for(lambda m: len(of(m, "DBIRTH")) >= 1)
            # The broker goes away and comes back: a new session, bdSeq 1.
            self.rec.close()
            self.broker.stop()
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["sparkplug"]["state"] != "online"))
            self.broker.start()
            self.rec = Recorder(self.broker)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NBIRTH")) >= 1, timeout=20)
            self.assertEqual(value(of(msgs, "NBIRTH")[0], "bdSeq"), "1")
            self.assertEqual(svc.json("/healthz")[1]["sparkplug"]["bdseq"], 1)
            svc.proc.send_signal(signal.SIGKILL)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NDEATH")) >= 1, timeout=20)
        finally:
            svc.stop()
        ndeath = of(msgs, "NDEATH")[0]
        self.assertEqual([(m["name"], m["type"], m["value"]) for m in ndeath["metrics"]], [("bdSeq", "Int64", "1")])
        self.assertNotIn("seq", ndeath)
        self.assertEqual(of(msgs, "DDEATH"), [])  # a killed node says nothing: the will speaks

    def test_a_clean_stop_publishes_ddeath_then_ndeath(self):
        svc = self.start("--replay", CIRCLE, "--rate", "1", "--loop")
        self.rec.wait_for(lambda m: len(of(m, "DDATA")) >= 2)
        self.assertEqual(svc.stop(), 0)
        msgs = self.rec.wait_for(lambda m: len(of(m, "NDEATH")) >= 1)
        kinds = [kind(t) for t, _ in msgs]
        self.assertEqual(kinds[-2:], ["DDEATH", "NDEATH"])
        last_seq = int(msgs[-3][1]["seq"])
        self.assertEqual(int(msgs[-2][1]["seq"]), (last_seq + 1) % 256)
        self.assertEqual(value(msgs[-1][1], "bdSeq"), "0")

    def test_a_stale_axis_is_null(self):
        # The X drive falls silent a second into the recording while Y and C go on: X goes stale,
        # and DDATA says so: Stale true, its position and the tool's place null (is_null).
        with open(CIRCLE) as f:
            lines = f.read().splitlines(keepends=True)
        silent = tempfile.NamedTemporaryFile("w", prefix="toolpose-x-silent-", suffix=".log", delete=False)
        first = float(lines[0].split()[0].strip("()"))
        for line in lines:
            if " 181#" in line and float(line.split()[0].strip("()")) > first + 1.0:
                continue
            silent.write(line)
        silent.close()
        self.addCleanup(os.unlink, silent.name)
        svc = self.start("--replay", silent.name, "--rate", "1", "--stale-ms", "200")
        try:
            dbirth = of(self.rec.wait_for(lambda m: len(of(m, "DBIRTH")) >= 1), "DBIRTH")[0]
            by_alias = {int(m["alias"]): m["name"] for m in dbirth["metrics"]}
            x_stale = next(a for a, n in by_alias.items() if n == "Axes/X/Stale")
            msgs = self.rec.wait_for(lambda m: any(
                int(m2["alias"]) == x_stale and m2["value"] is True for p in of(m, "DDATA") for m2 in p["metrics"]),
                timeout=20)
        finally:
            svc.stop()
        last = {}
        for p in of(msgs, "DDATA"):
            for m in p["metrics"]:
                last[by_alias[int(m["alias"])]] = m
        self.assertIs(last["Axes/X/Stale"]["value"], True)
        # Tahu shows null only for is_null: a Double without its value field decodes as 0.
        self.assertIsNone(last["Axes/X/Position"]["value"])
        self.assertEqual(last["Axes/X/Position"]["type"], "Double")
        self.assertIsNone(last["Tool/Position/X"]["value"])


class PrimaryHost(unittest.TestCase):
    def setUp(self):
        self.broker = Broker()
        self.url = f"mqtt://127.0.0.1:{self.broker.port}"
        self.rec = Recorder(self.broker)
        self.state_topic = "spBv1.0/STATE/scada1"

    def tearDown(self):
        self.rec.close()
        self.broker.close()

    def test_births_wait_for_the_host_and_its_going_offline_ends_the_session(self):
        svc = Service("--sparkplug", self.url, "--sparkplug-group", GROUP, "--sparkplug-node", NODE,
                      "--sparkplug-primary-host", "scada1", "--replay", CIRCLE, "--rate", "1", "--loop")
        try:
            self.assertTrue(svc.wait_for(
                lambda: svc.json("/healthz")[1]["sparkplug"]["state"] == "waiting_for_primary_host"))
            self.assertEqual(svc.json("/healthz")[1]["status"], "degraded")
            # No birth yet: births come only after the host's online STATE (it has none yet).
            self.assertEqual(labelled(svc, "toolpose_sparkplug_messages_total", "NBIRTH", "type"), 0)
            self.assertEqual([kind(t) for t, _ in self.rec.messages()], [])
            t0 = int(time.time() * 1000)
            publish(self.broker, self.state_topic, json.dumps({"online": True, "timestamp": t0}), retain=True)
            msgs = self.rec.wait_for(lambda m: len(of(m, "DBIRTH")) >= 1)
            self.assertEqual(value(of(msgs, "NBIRTH")[0], "bdSeq"), "0")
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["sparkplug"]["state"] == "online"))
            # An offline message older than the online one changes nothing.
            publish(self.broker, self.state_topic, json.dumps({"online": False, "timestamp": t0 - 1000}))
            self.assertTrue(svc.wait_for(lambda: labelled(svc, "toolpose_sparkplug_states_total", "stale") == 1))
            self.assertEqual(svc.json("/healthz")[1]["sparkplug"]["state"], "online")
            # The host goes offline: DDEATH, NDEATH, and the node disconnects.
            publish(self.broker, self.state_topic, json.dumps({"online": False, "timestamp": t0 + 1000}),
                    retain=True)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NDEATH")) >= 1)
            self.assertEqual([kind(t) for t, _ in msgs][-2:], ["DDEATH", "NDEATH"])
            # It reconnects (a new session, bdSeq 1) and waits for the host again.
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["sparkplug"]["bdseq"] == 1, timeout=10))
            self.assertTrue(svc.wait_for(
                lambda: svc.json("/healthz")[1]["sparkplug"]["state"] == "waiting_for_primary_host", timeout=10))
            publish(self.broker, self.state_topic, json.dumps({"online": True, "timestamp": t0 + 2000}), retain=True)
            msgs = self.rec.wait_for(lambda m: len(of(m, "NBIRTH")) >= 2)
            self.assertEqual(value(of(msgs, "NBIRTH")[1], "bdSeq"), "1")
        finally:
            svc.stop()
        self.assertIn("Sparkplug: waiting for primary host scada1", svc.proc_stderr)


class Options(unittest.TestCase):
    def run_toolposed(self, *args):
        return toolposed_fails("--replay", CIRCLE, *args)

    def test_bad_options_are_named(self):
        cases = [
            (["--sparkplug", "mqtt://127.0.0.1:1"], "--sparkplug needs --sparkplug-group GROUP"),
            (["--sparkplug", "http://x", "--sparkplug-group", "G"],
             "--sparkplug: expected mqtt://HOST[:PORT] or mqtts://HOST[:PORT], got 'http://x'"),
            (["--sparkplug", "mqtt://127.0.0.1:1", "--sparkplug-group", "Plant/1"],
             "--sparkplug-group: 'Plant/1' has characters a Sparkplug id cannot have"),
            (["--sparkplug-group", "G"], "--sparkplug-group requires --sparkplug"),
            (["--mqtt-username", "u"], "--mqtt-username requires --mqtt or --sparkplug"),
        ]
        for args, message in cases:
            r = self.run_toolposed(*args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))
            self.assertIn("toolposed: " + message, r.stderr)


if __name__ == "__main__":
    unittest.main()
