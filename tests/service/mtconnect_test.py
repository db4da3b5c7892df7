"""MTConnect: the test plays the agent against toolposed's SHDR adapter — the snapshot on
connect, the line grammar, values that parse back to the pose's numbers, PING/PONG, updates only
for changed keys, UNAVAILABLE when the source stops, several agents, an agent that never reads —
and every device document validates against the MTConnect 2.5 schema with xmllint."""
import math
import os
import re
import socket
import subprocess
import tempfile
import time
import unittest

from harness import SOURCE_DIR, TOOLPOSE, Service, data, wait_until

SCHEMA = os.path.join(SOURCE_DIR, "tests", "data", "mtconnect", "MTConnectDevices_2.5_1.0.xsd")
CIRCLE = data("examples/recordings/circle.log")
TIME = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{6}Z$")
KEYS = {"avail", "C_act", "X_act", "Y_act", "tool_pos", "tool_orient", "feed"}


def shdr_port(svc):
    return int(svc.json("/healthz")[1]["shdr"]["listen"].rsplit(":", 1)[1])


class Agent:
    """An agent's side of an SHDR connection: lines as (time, {key: value})."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.buf = b""

    def line(self, timeout=5):
        self.sock.settimeout(timeout)
        while b"\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError("the adapter closed the connection")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return line.decode()

    def update(self, timeout=5):
        text = self.line(timeout)
        if text.startswith("*"):
            return text, None
        fields = text.split("|")
        assert len(fields) % 2 == 1, text
        return fields[0], dict(zip(fields[1::2], fields[2::2]))

    def drain(self):
        """Reads whatever has arrived, without waiting; returns the number of bytes."""
        self.sock.setblocking(False)
        n = 0
        try:
            while True:
                chunk = self.sock.recv(1 << 20)
                if not chunk:
                    break
                n += len(chunk)
        except BlockingIOError:
            pass
        finally:
            self.sock.setblocking(True)
        self.buf = self.buf[-65536:] if n else self.buf  # keep memory bounded; lines not needed
        return n

    def close(self):
        self.sock.close()


def euler_xyz(R):
    """Intrinsic XYZ (R = Rx(a)·Ry(b)·Rz(c)) in degrees, away from gimbal lock."""
    b = math.asin(max(-1.0, min(1.0, R[0][2])))
    a = math.atan2(-R[1][2], R[2][2])
    c = math.atan2(-R[0][1], R[0][0])
    return [math.degrees(a), math.degrees(b), math.degrees(c)]


class Adapter(unittest.TestCase):
    def test_snapshot_grammar_and_values_equal_to_the_pose(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--shdr", "0", "--history", "5000")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
            agent = Agent(shdr_port(svc))
            t, snapshot = agent.update()
            self.assertRegex(t, TIME)
            self.assertEqual(set(snapshot), KEYS)  # every key, in one line
            self.assertEqual(snapshot["avail"], "AVAILABLE")
            # The values are those of the pose with that time, exactly.
            page = svc.json("/api/v1/poses?last=2000")[1]["poses"]
            pose = next(p for p in page if p["time"] == t)
            # The feed in mm/s (PATH_FEEDRATE), the pose's feed is per minute; UNAVAILABLE when the
            # pose has no velocity (the first of each loop: its samples' times went back).
            if pose["velocity"] is None:
                self.assertEqual(snapshot["feed"], "UNAVAILABLE")
            else:
                self.assertAlmostEqual(float(snapshot["feed"]), pose["velocity"]["feed"] / 60, places=9)
            for axis in ("C", "X", "Y"):
                self.assertEqual(float(snapshot[axis + "_act"]), pose["joints"][axis]["value"], axis)
            self.assertEqual([float(v) for v in snapshot["tool_pos"].split()], pose["position"])
            orient = [float(v) for v in snapshot["tool_orient"].split()]
            for got, want in zip(orient, euler_xyz(pose["rotation_matrix"])):
                self.assertAlmostEqual(got, want, places=9)
            # Afterwards only keys whose value changed, at most --shdr-rate-hz (10) a second.
            last = dict(snapshot)
            times = []
            deadline = time.time() + 2
            while time.time() < deadline:
                t, values = agent.update()
                self.assertRegex(t, TIME)
                times.append(time.time())
                for k, v in values.items():
                    self.assertIn(k, KEYS)
                    self.assertNotEqual(v, last[k], k)
                    last[k] = v
            self.assertGreater(len(times), 10)
            self.assertLess(len(times), 30)
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_ping_pong(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--shdr", "0")
        try:
            agent = Agent(shdr_port(svc))
            agent.update()  # the snapshot
            sent = time.time()
            agent.sock.sendall(b"* PING\n")
            while True:
                text = agent.line()
                if text.startswith("*"):
                    break
            self.assertEqual(text, "* PONG 10000")
            self.assertLess(time.time() - sent, 1.0)
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_unavailable_when_the_source_stops(self):
        log = os.path.join(tempfile.mkdtemp(prefix="toolpose-shdr-"), "short.log")
        subprocess.run([TOOLPOSE, "sim", "circle", "--duration", "1", "--rate", "100", "--out", log], check=True)
        svc = Service("--replay", log, "--rate", "1", "--shdr", "0", "--stale-ms", "300")
        try:
            agent = Agent(shdr_port(svc))
            seen = {}
            deadline = time.time() + 10
            while time.time() < deadline and seen.get("X_act") != "UNAVAILABLE":
                t, values = agent.update()
                if values:
                    seen.update(values)
            self.assertEqual(seen["X_act"], "UNAVAILABLE")
            self.assertEqual(seen["avail"], "UNAVAILABLE")
            self.assertEqual(seen["tool_pos"], "UNAVAILABLE")
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_several_agents_and_one_that_never_reads(self):
        svc = Service("--replay", CIRCLE, "--rate", "10", "--loop", "--shdr", "0", "--shdr-rate-hz", "0")
        try:
            port = shdr_port(svc)
            mute = socket.create_connection(("127.0.0.1", port))  # never reads, never pings
            mute.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            agents = [Agent(port) for _ in range(3)]
            for a in agents:
                t, snapshot = a.update()
                self.assertEqual(set(snapshot), KEYS)
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["shdr"]["agents"] == 4))
            # The mute agent's backlog passes 1 MiB (or it stays silent 20 s): dropped; the others
            # and the data path go on. The three agents ping, as agents do.
            before = float(re.search(r"^toolpose_poses_total (\S+)$", svc.get("/metrics")[1].decode(), re.M).group(1))
            dropped = 0

            def mute_dropped():
                nonlocal dropped
                for a in agents:
                    a.sock.sendall(b"* PING\n")
                    a.drain()  # these read everything, as agents do
                m = svc.get("/metrics")[1].decode()
                dropped = float(re.search(r"^toolpose_shdr_agents_dropped_total (\S+)$", m, re.M).group(1))
                return dropped >= 1

            wait_until(mute_dropped, 40)
            self.assertEqual(dropped, 1)
            after = float(re.search(r"^toolpose_poses_total (\S+)$", svc.get("/metrics")[1].decode(), re.M).group(1))
            self.assertGreater(after, before)
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["shdr"]["agents"] == 3))
            for a in agents:
                a.buf = b""
                served = 0

                def heard(agent=a):
                    nonlocal served
                    served += agent.drain()
                    return served > 0

                wait_until(heard, 5)
                self.assertGreater(served, 0)  # still served
                a.close()
            mute.close()
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_canopen_drives_as_keys(self):
        machine = data("examples/machines/mill-turn-canopen.json")
        svc = Service("--machine", machine, "--replay", data("examples/recordings/mill-turn-canopen-circle.log"),
                      "--rate", "1", "--loop", "--shdr", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
            agent = Agent(shdr_port(svc))
            t, seen = agent.update()
            self.assertIn("X_drive", seen)
            # C's statusword is in its TPDO2, after the PDO that completes a period: known from the
            # second period on.
            deadline = time.time() + 5
            while time.time() < deadline and seen.get("C_drive") != "operation_enabled":
                t, values = agent.update()
                seen.update(values or {})
            self.assertEqual(seen["X_drive"], "operation_enabled")
            self.assertEqual(seen["C_drive"], "operation_enabled")
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)


    def test_tool_number_follows_the_tool_changes(self):
        # docs/interface.md, "Tools": the key tool_number, the pose's active tool.
        svc = Service("--machine", data("examples/machines/mill-turn-5axis.json"), "--replay",
                      data("examples/recordings/mill-turn-5axis-tool-change.log"), "--rate", "2",
                      "--shdr", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["status"] == "ok"))
            agent = Agent(shdr_port(svc))
            seen = []
            deadline = time.time() + 10
            while time.time() < deadline and (not seen or seen[-1] != "7"):
                t, values = agent.update()
                if values and "tool_number" in values and (not seen or seen[-1] != values["tool_number"]):
                    seen.append(values["tool_number"])
            self.assertEqual(seen, ["1", "2", "7"])
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)


class DeviceDocuments(unittest.TestCase):
    def validate(self, xml, name):
        with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as f:
            f.write(xml)
        try:
            r = subprocess.run(["xmllint", "--noout", "--schema", SCHEMA, f.name], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, name + ": " + r.stderr)
        finally:
            os.unlink(f.name)

    def test_every_example_machine_validates(self):
        machines = [None] + sorted(os.path.join(SOURCE_DIR, "examples/machines", f)
                                   for f in os.listdir(os.path.join(SOURCE_DIR, "examples/machines"))
                                   if f.endswith(".json"))
        machines.append(data("tests/data/machines/odd-names.json"))  # spaces, quotes, <, &, |
        machines.append(data("tests/data/urdf/arm.urdf"))  # a URDF robot, in its own joint names
        for m in machines:
            with self.subTest(m):
                args = [TOOLPOSE, "mtconnect-devices"] + (["--machine", m] if m else [])
                xml = subprocess.run(args, capture_output=True, text=True, check=True).stdout
                self.validate(xml, m or "default")
                ids = re.findall(r' id="([^"]+)"', xml)
                self.assertEqual(len(ids), len(set(ids)), "ids are unique")
                for i in ids:
                    self.assertRegex(i, r"^[A-Za-z_][A-Za-z0-9_]*$")

    def test_the_service_serves_the_same_document_with_its_keys(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--shdr", "0", "--mtconnect-uuid", "cell-7")
        try:
            r, body = svc.get("/api/v1/mtconnect/devices")
            self.assertEqual(r.status, 200)
            self.assertEqual(r.getheader("Content-Type"), "application/xml")
            xml = body.decode()
            self.validate(xml, "served")
            self.assertIn('uuid="cell-7"', xml)
            data_items = set(re.findall(r'<DataItem id="([^"]+)"', xml))
            agent = Agent(shdr_port(svc))
            t, snapshot = agent.update()
            self.assertEqual(set(snapshot), data_items)  # every SHDR key is a DataItem and back
            agent.close()
        finally:
            self.assertEqual(svc.stop(), 0)


if __name__ == "__main__":
    unittest.main()
