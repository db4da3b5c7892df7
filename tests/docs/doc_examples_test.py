"""The shell examples of the README and the guides, run as a reader would run them (CTest
docs.examples). A fenced block after an `<!-- example -->` line runs in one bash (a variable set
on one line is there on the next; it stops at the first command that fails) in a scratch folder
that sees the clone's examples/ and tests/, and must succeed; when the next fenced block follows
an `<!-- output -->` line, what the block printed on stdout must be that block. A fenced block
after `<!-- transcript -->` holds `$ COMMAND` lines each followed by what it prints (stdout and
stderr), compared as shown whatever the exit code. `build/tools/toolpose` and
`build/service/toolposed` stand for the programs under test ($TOOLPOSE, $TOOLPOSED), so the
examples keep the paths a user types.
"""
import glob
import os
import re
import subprocess
import tempfile
import unittest

ROOT = os.environ.get("TOOLPOSE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
TOOLPOSE = os.path.abspath(os.environ["TOOLPOSE"])
TOOLPOSED = os.path.abspath(os.environ["TOOLPOSED"])
DOCS = ["README.md"] + sorted(os.path.relpath(p, ROOT)
                              for p in glob.glob(os.path.join(ROOT, "docs", "guides", "*.md")))


def blocks(text):
    """(marker, fenced block lines, following output block or None, line number) per marker."""
    lines = text.split("\n")
    out = []
    i = 0
    def fence(k):  # the fenced block starting at or after line k: (body, index after it)
        while k < len(lines) and not lines[k].startswith("```"):
            if lines[k].strip():
                return None, k
            k += 1
        if k >= len(lines):
            return None, k
        j = k + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        return lines[k + 1:j], j + 1
    while i < len(lines):
        m = re.match(r"^<!-- (example|transcript) -->$", lines[i].strip())
        if not m:
            i += 1
            continue
        body, after = fence(i + 1)
        if body is None:
            raise AssertionError(f"line {i + 1}: <!-- {m.group(1)} --> is not followed by a fenced block")
        expected = None
        k = after
        while k < len(lines) and not lines[k].strip():
            k += 1
        if m.group(1) == "example" and k < len(lines) and lines[k].strip() == "<!-- output -->":
            expected, after = fence(k + 1)
        out.append((m.group(1), body, expected, i + 1))
        i = after
    return out


def commands(body):
    cmds, current = [], ""
    for line in body:
        if line.rstrip().endswith("\\"):
            current += line.rstrip()[:-1] + " "
            continue
        current += line
        if current.strip() and not current.strip().startswith("#"):
            cmds.append(current.strip())
        current = ""
    return cmds


def programs(cmd):
    return cmd.replace("build/tools/toolpose", TOOLPOSE).replace("build/service/toolposed", TOOLPOSED)


class DocExamples(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        for d in ("examples", "tests"):
            os.symlink(os.path.join(os.path.abspath(ROOT), d), os.path.join(self.tmp.name, d))

    def tearDown(self):
        self.tmp.cleanup()

    def run_cmd(self, cmd):
        return subprocess.run(["bash", "-c", programs(cmd)], cwd=self.tmp.name,
                              capture_output=True, text=True, timeout=120)

    def test_the_marked_examples_run_and_print_what_the_docs_show(self):
        ran = 0
        for doc in DOCS:
            with open(os.path.join(ROOT, doc)) as f:
                text = f.read()
            for kind, body, expected, line in blocks(text):
                where = f"{doc}:{line}"
                if kind == "example":
                    # One shell for the block, as a reader pastes it (a variable set on one line
                    # is there on the next); it stops at the first command that fails.
                    with self.subTest(where=where):
                        r = self.run_cmd("set -e\n" + "\n".join(body))
                        self.assertEqual(r.returncode, 0, f"{where}:\n{r.stderr}")
                        printed = r.stdout
                        ran += len(commands(body))
                    if expected is not None:
                        with self.subTest(where=where, output=True):
                            self.assertEqual(printed.rstrip("\n").split("\n"),
                                             [l.rstrip() for l in expected], where)
                else:
                    shown = "\n".join(body)
                    for part in re.split(r"^\$ ", shown, flags=re.M)[1:]:
                        cmd, _, want = part.partition("\n")
                        with self.subTest(where=where, cmd=cmd):
                            r = self.run_cmd(cmd)
                            self.assertEqual((r.stdout + r.stderr).rstrip("\n"), want.rstrip("\n"),
                                             f"{where}: {cmd}")
                            ran += 1
        # The README's tour and the guides' examples are marked: a marker lost is a test lost.
        self.assertGreaterEqual(ran, 20)


if __name__ == "__main__":
    unittest.main()
