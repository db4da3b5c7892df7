"""toolpose's reading of a CANopen bus against a second implementation, Wireshark's CANopen
dissector (Debian's tshark reads candump logs): the traffic `toolpose sim` writes for the CANopen
example machine — boot-up, NMT start, SYNC, TPDOs, heartbeats, an EMCY on a fault — plus frames
written by hand (an NMT stop of one node, the stopped heartbeat, an error reset, a SYNC with a
counter, an SDO request), decoded by `toolpose decode --all` and dissected by tshark. Every frame
must be the same kind of frame for both, of the same node, with the same NMT state, command,
error code and register, PDO number and length."""
import json
import os
import subprocess
import tempfile
import unittest

TOOLPOSE = os.environ["TOOLPOSE"]
SOURCE = os.environ["TOOLPOSE_SOURCE_DIR"]
MACHINE = os.path.join(SOURCE, "examples/machines/mill-turn-canopen.json")
FIELDS = ["frame.number", "can.id", "canopen.function_code", "canopen.node_id",
          "canopen.nmt_guard.state", "canopen.em.err_code", "canopen.em.err_reg",
          "canopen.nmt_ctrl.cd", "canopen.nmt_ctrl.node_id", "canopen.sync.counter",
          "canopen.pdo.data.bytes"]
NMT_STATES = {0x00: "boot-up", 0x04: "stopped", 0x05: "operational", 0x7F: "pre-operational"}
NMT_COMMANDS = {0x01: "start", 0x02: "stop", 0x80: "enter_pre_operational", 0x81: "reset_node",
                0x82: "reset_communication"}
HAND_WRITTEN = """(1765000000.250000) can0 000#0202
(1765000000.260000) can0 702#04
(1765000000.270000) can0 081#0000000000000000
(1765000000.280000) can0 080#07
(1765000000.290000) can0 601#4064600000000000
(1765000000.300000) can0 000#8100
"""


def tshark(log):
    args = ["tshark", "-r", log, "-d", "can.subdissector,canopen", "-T", "fields",
            "-E", "separator=,", "-E", "occurrence=f"]
    for f in FIELDS:
        args += ["-e", f]
    out = subprocess.run(args, capture_output=True, text=True, timeout=120, check=True).stdout
    rows = []
    for line in out.splitlines():
        values = line.split(",")
        rows.append(dict(zip(FIELDS, values)))
    return rows


def number(text):
    return int(text, 0) if text else None


class AgainstWireshark(unittest.TestCase):
    def test_every_frame_is_read_alike(self):
        with tempfile.TemporaryDirectory() as tmp:
            log = os.path.join(tmp, "bus.log")
            subprocess.run([TOOLPOSE, "sim", "circle", "--machine", MACHINE, "--duration", "0.5",
                            "--rate", "200", "--fault", "Y@0.1", "--out", log], check=True)
            with open(log, "a") as f:
                f.write(HAND_WRITTEN)
            decoded = [json.loads(line) for line in subprocess.run(
                [TOOLPOSE, "decode", log, "--machine", MACHINE, "--all"], capture_output=True,
                text=True, check=True).stdout.splitlines()]
            dissected = tshark(log)
        self.assertEqual(len(decoded), len(dissected))
        kinds = {}
        for ours, theirs in zip(decoded, dissected):
            with self.subTest(frame=theirs["frame.number"]):
                self.assertEqual(ours["id"], int(theirs["can.id"]))
                fc, node = number(theirs["canopen.function_code"]), number(theirs["canopen.node_id"])
                kind = ours["message"]
                kinds[kind] = kinds.get(kind, 0) + 1
                if fc == 0x0:
                    self.assertEqual(kind, "NMT")
                    self.assertEqual(ours["signals"]["command"], NMT_COMMANDS[number(theirs["canopen.nmt_ctrl.cd"])])
                    self.assertEqual(ours["node"], number(theirs["canopen.nmt_ctrl.node_id"]))
                elif fc == 0x1 and node == 0:
                    self.assertEqual(kind, "SYNC")
                    self.assertEqual(ours["signals"].get("counter"), number(theirs["canopen.sync.counter"]))
                elif fc == 0x1:
                    self.assertEqual(kind, "EMCY")
                    self.assertEqual(ours["node"], node)
                    self.assertEqual(int(ours["signals"]["error_code"], 16), number(theirs["canopen.em.err_code"]))
                    self.assertEqual(int(ours["signals"]["error_register"], 16), number(theirs["canopen.em.err_reg"]))
                elif fc == 0xE:
                    self.assertEqual(kind, "HEARTBEAT")
                    self.assertEqual(ours["node"], node)
                    self.assertEqual(ours["signals"]["state"], NMT_STATES[number(theirs["canopen.nmt_guard.state"])])
                elif fc in (0x3, 0x5, 0x7, 0x9):  # TPDO1–4 on the predefined connection set
                    self.assertEqual(kind, f"TPDO{(fc - 1) // 2}")
                    self.assertEqual(ours["node"], node)
                    self.assertTrue(ours["signals"])
                    # The bytes tshark shows are the bytes the mapping was laid over.
                    self.assertEqual(len(theirs["canopen.pdo.data.bytes"]) // 2,
                                     {1: 6, 2: 7, 3: 8}[node] if kind == "TPDO1" else 5)
                else:  # an SDO request: no PDO, no protocol frame toolpose reads
                    self.assertEqual(fc, 0xC)
                    self.assertIsNone(kind)
        # The traffic had every kind in it.
        self.assertEqual(set(kinds), {"NMT", "SYNC", "EMCY", "HEARTBEAT", "TPDO1", "TPDO2", None})
        self.assertEqual(kinds["EMCY"], 2)


if __name__ == "__main__":
    unittest.main()
