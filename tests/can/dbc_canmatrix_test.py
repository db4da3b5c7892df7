"""toolpose's DBC importer and decoder against a second implementation, canmatrix (Debian's
python3-canmatrix): every corpus file and fixture is loaded by both, random payloads of every
message are decoded by both, and the signals present and their values must agree.

canmatrix is run by Debian's own interpreter (/usr/bin/python3), where the package lives.
Messages where canmatrix 0.9.5 is known to read the file otherwise are skipped and counted:
more than one top-level multiplexor (it decodes only one), a bare `m` multiplexer (it ignores
it), float signals."""
import json
import os
import random
import subprocess
import sys
import tempfile
import unittest

TOOLPOSE = os.environ["TOOLPOSE"]
SOURCE = os.environ["TOOLPOSE_SOURCE_DIR"]
FILES = sorted(
    [os.path.join(SOURCE, "tests/data/dbc-corpus", f) for f in os.listdir(os.path.join(SOURCE, "tests/data/dbc-corpus")) if f.endswith(".dbc")]
    + [os.path.join(SOURCE, "tests/data/dbc-fixtures", f) for f in ("field-habits.dbc", "windows-1252.dbc", "extended-mux.dbc")])

# Runs in /usr/bin/python3: loads a DBC with canmatrix and decodes the given frames.
CANMATRIX = r'''
import json, sys, warnings
warnings.simplefilter("ignore")
import canmatrix.formats
path, frames = sys.argv[1], json.load(sys.stdin)
db = canmatrix.formats.loadp_flat(path)
out = []
for fr in frames:
    m = db.frame_by_id(canmatrix.ArbitrationId(id=fr["id"], extended=fr["extended"]))
    if m is None:
        out.append(None); continue
    tops = [s for s in m.signals if s.multiplex == "Multiplexor" and not s.muxer_for_signal]
    floats = any(s.is_float for s in m.signals)
    bare_m = not tops and any(isinstance(s.multiplex, int) for s in m.signals)
    if len(tops) > 1 or floats or bare_m:
        out.append("skip"); continue
    d = m.decode(bytes(fr["data"]))
    out.append({k: [int(v.raw_value), float(v.phys_value)] for k, v in d.items()})
print(json.dumps(out))
'''


def last_json_line(text):
    """canmatrix prints its own notes on stdout before the answer."""
    return json.loads(text.strip().splitlines()[-1])


def toolpose_decode(path, frames):
    with tempfile.NamedTemporaryFile("w", suffix=".log", delete=False) as log:
        for i, fr in enumerate(frames):
            ident = f"{fr['id']:08X}" if fr["extended"] else f"{fr['id']:03X}"
            sep = "##0" if len(fr["data"]) > 8 else "#"  # CAN FD frames for messages over 8 bytes
            log.write(f"({1 + i}.000000) can0 {ident}{sep}{bytes(fr['data']).hex().upper()}\n")
    r = subprocess.run([TOOLPOSE, "decode", log.name, "--dbc", path, "--all"], capture_output=True, text=True, timeout=120)
    os.unlink(log.name)
    if r.returncode != 0:
        raise AssertionError(r.stderr)
    return [json.loads(l) for l in r.stdout.splitlines()]


class AgainstCanmatrix(unittest.TestCase):
    def test_every_file_decodes_alike(self):
        rng = random.Random(20261216)
        compared = skipped = 0
        for path in FILES:
            with self.subTest(os.path.basename(path)):
                check = json.loads(subprocess.run([TOOLPOSE, "decode", "--check", "--dbc", path], capture_output=True,
                                                  text=True, check=True).stdout)
                self.assertGreater(check["messages"], 0)
                ids = self.message_ids(path)
                frames = []
                for ident, extended, size in ids:
                    for _ in range(4):
                        frames.append({"id": ident, "extended": extended, "data": [rng.randrange(256) for _ in range(size)]})
                ours = toolpose_decode(path, frames)
                theirs = last_json_line(subprocess.run(["/usr/bin/python3", "-c", CANMATRIX, path], input=json.dumps(frames),
                                                       capture_output=True, text=True, check=True).stdout)
                self.assertEqual(len(ours), len(frames))
                for fr, a, b in zip(frames, ours, theirs):
                    if b == "skip":
                        skipped += 1
                        continue
                    self.assertIsNotNone(b, fr)
                    self.assertIsNotNone(a["message"], fr)
                    self.assertEqual(set(a["signals"]), set(b), (fr, a["message"]))
                    for name, value in a["signals"].items():
                        raw, phys = b[name]
                        if isinstance(value, str):  # a value description: canmatrix's raw value names it
                            continue
                        self.assertAlmostEqual(value, phys, delta=1e-9 * max(1.0, abs(phys)), msg=(fr, name))
                    compared += 1
        print(f"{compared} frames compared, {skipped} skipped (several multiplexors, a bare m, float signals)", file=sys.stderr)
        self.assertGreater(compared, 3500)

    @staticmethod
    def message_ids(path):
        """(id, extended, size) of every message, from canmatrix (an independent reading)."""
        code = ("import json,sys,warnings; warnings.simplefilter('ignore'); import canmatrix.formats;"
                "db=canmatrix.formats.loadp_flat(sys.argv[1]);"
                "print(json.dumps([[f.arbitration_id.id, f.arbitration_id.extended, f.size] for f in db.frames"
                " if f.arbitration_id.id <= 0x1FFFFFFF]))")
        r = subprocess.run(["/usr/bin/python3", "-c", code, path], capture_output=True, text=True, check=True)
        fd = [8, 12, 16, 20, 24, 32, 48, 64]
        return [(i, e, s if s <= 8 else next(n for n in fd if n >= s)) for i, e, s in last_json_line(r.stdout) if s > 0]


if __name__ == "__main__":
    unittest.main()
