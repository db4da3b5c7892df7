"""toolpose's EDS reader and PDO decoding against another CANopen implementation, node-canopen
(npm "canopen", installed into tests/node by scripts/install-deps; tests/node/eds_oracle.js).

- Drive descriptions as node-canopen writes them (decimal values, lower-case hex section names,
  mapping counts without a value) read to the same TPDOs in both.
- Every other EDS/DCF of the project that node-canopen reads at all reads the same in both; the
  ones it cannot read (its own limits: section names are case-sensitive to it, it reads no
  `$NODEID` expressions nor a DCF's ParameterValue, a TPDO without its mapping record is an
  error to it) are printed with its reason.
- TPDO frames sent by node-canopen's PDO protocol, with each type's extreme values, decode in
  `toolpose decode --eds` to the values node-canopen set."""
import glob
import json
import os
import shutil
import subprocess
import tempfile
import unittest

TOOLPOSE = os.environ["TOOLPOSE"]
SOURCE = os.environ["TOOLPOSE_SOURCE_DIR"]
ORACLE_DIR = os.path.join(SOURCE, "tests/node")
ORACLE = os.path.join(ORACLE_DIR, "eds_oracle.js")
NODE = shutil.which("node") or "/usr/bin/node"


def oracle(*args):
    r = subprocess.run([NODE, ORACLE, *args], cwd=ORACLE_DIR, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in r.stdout.splitlines()]


def toolpose_tpdos(path):
    r = subprocess.run([TOOLPOSE, "decode", "--check", "--eds", path], capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"toolpose refused {path}: {r.stderr.strip()}")
    check = json.loads(r.stdout)
    (node,) = check["canopen"]["nodes"]
    return node["tpdos"]


class AgainstNodeCanopen(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.path.isdir(os.path.join(ORACLE_DIR, "node_modules", "canopen")):
            raise AssertionError("node-canopen is not installed in tests/node: run scripts/install-deps")
        cls.tmp = tempfile.mkdtemp(prefix="toolpose-node-canopen-")
        oracle("write", cls.tmp)
        cls.written = sorted(glob.glob(os.path.join(cls.tmp, "*.eds")))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_files_node_canopen_writes_read_to_the_same_tpdos(self):
        self.assertEqual([os.path.basename(f) for f in self.written], ["nc-encoder.eds", "nc-servo.eds"])
        for entry in oracle("read", *self.written):
            with self.subTest(file=os.path.basename(entry["file"])):
                self.assertNotIn("error", entry)
                self.assertTrue(entry["tpdos"])
                self.assertEqual(toolpose_tpdos(entry["file"]), entry["tpdos"])

    def test_the_projects_drive_files_read_the_same_where_node_canopen_reads_them(self):
        files = sorted(glob.glob(os.path.join(SOURCE, "examples/machines/drives/*"))
                       + glob.glob(os.path.join(SOURCE, "tests/data/eds/*")))
        compared = 0
        for entry in oracle("read", *files):
            name = os.path.relpath(entry["file"], SOURCE)
            if "error" in entry or not entry["tpdos"]:
                print(f"{name}: node-canopen cannot read it ({entry.get('error', 'it finds no valid TPDO')})")
                continue
            with self.subTest(file=name):
                self.assertEqual(toolpose_tpdos(entry["file"]), entry["tpdos"])
                compared += 1
        # The committed file node-canopen wrote (tests/data/eds/) is always one of them.
        self.assertGreaterEqual(compared, 1)

    def test_frames_node_canopen_sends_decode_to_its_values(self):
        for path in self.written:
            with self.subTest(file=os.path.basename(path)):
                sent = oracle("frames", path, "12")
                log = os.path.join(self.tmp, os.path.basename(path) + ".log")
                with open(log, "w") as f:
                    f.write("".join(s["line"] + "\n" for s in sent))
                r = subprocess.run([TOOLPOSE, "decode", "--eds", path, log], capture_output=True, text=True, check=True)
                decoded = [json.loads(line) for line in r.stdout.splitlines()]
                self.assertEqual(len(decoded), len(sent))
                kinds = set()
                for s, d in zip(sent, decoded):
                    self.assertEqual(d["id"], int(s["line"].split()[2].split("#")[0], 16))
                    self.assertEqual(set(d["signals"]), set(s["values"]), s["line"])
                    for obj, text in s["values"].items():
                        value = d["signals"][obj]
                        kinds.add(type(value))
                        if isinstance(value, int):
                            self.assertEqual(value, int(text), f"{s['line']}: {obj}")
                        else:
                            self.assertEqual(value, float(text), f"{s['line']}: {obj}")
                self.assertIn(int, kinds)
        # Each type's extremes went through: the 64-bit minimum among them.
        self.assertIn("-9223372036854775808", {v for s in oracle("frames", self.written[0], "12") for v in s["values"].values()})


if __name__ == "__main__":
    unittest.main(verbosity=2)
