"""Tools against KDL (Debian's python3-pykdl), sharing no code with toolpose: the 5-axis example's
machine file and LinuxCNC tool table are read here, the tree built as KDL segments with the
active tool as one more fixed segment after the mount frame, and every pose of
`toolpose replay` of the recording with tool changes must give that tree's spindle → tip pose to
1e-9 mm. Which tool each pose uses is worked out here from the recording's own PLC_ToolState
frames (the newest at or before the pose's time), not taken from toolpose."""
import json
import math
import os
import re
import subprocess
import unittest

import PyKDL as kdl

TOOLPOSE = os.environ["TOOLPOSE"]
EXAMPLES = os.path.join(os.environ["TOOLPOSE_SOURCE_DIR"], "examples")
MACHINE = os.path.join(EXAMPLES, "machines", "mill-turn-5axis.json")
RECORDING = os.path.join(EXAMPLES, "recordings", "mill-turn-5axis-tool-change.log")


def read_table(path):
    """LinuxCNC's tool.tbl, read the simple way: T, P, X, Y, Z words, `;` comments."""
    tools = {}
    with open(path, encoding="utf-8") as f:
        lines = f.readlines()
    for line in lines:
        body = line.split(";", 1)[0].split()
        if not body:
            continue
        words = {w[0].upper(): w[1:] for w in body}
        tools[int(words["T"])] = [float(words.get(k, 0)) for k in "XYZ"]
    return tools


def rpy(deg):
    return kdl.Rotation.RPY(*[math.radians(a) for a in deg])


class Tree:
    def __init__(self, machine, tool_offset_mm):
        self.machine = machine
        joints = list(machine["joints"])
        tools = machine["tools"]
        self.tree = kdl.Tree("base")
        self.types = {}
        for j in joints:
            self.types[j["name"]] = j["type"]
        self._add("base", joints, tools, tool_offset_mm)

    def _add(self, link, joints, tools, offset):
        for j in joints:
            if j["parent"] != link:
                continue
            origin = j.get("origin", {})
            f = kdl.Frame(rpy(origin.get("rpy", [0, 0, 0])),
                          kdl.Vector(*[v / 1000 for v in origin.get("xyz", [0, 0, 0])]))
            axis = kdl.Vector(*j.get("axis", [1, 0, 0]))
            if j["type"] in ("revolute", "continuous"):
                joint = kdl.Joint(j["name"], f.p, f.M * axis, kdl.Joint.RotAxis)
            elif j["type"] == "prismatic":
                joint = kdl.Joint(j["name"], f.p, f.M * axis, kdl.Joint.TransAxis)
            else:
                joint = kdl.Joint(j["name"], kdl.Joint.Fixed)
            self.tree.addSegment(kdl.Segment(j["child"], joint, f), link)
            self._add(j["child"], joints, tools, offset)
        if link == tools["mount_frame"]:
            tip = kdl.Frame(kdl.Rotation(), kdl.Vector(*[v / 1000 for v in offset]))
            self.tree.addSegment(kdl.Segment(tools["tip_frame"], kdl.Joint("tip", kdl.Joint.Fixed), tip),
                                 link)

    def root_to(self, link, values):
        chain = self.tree.getChain("base", link)
        names = [chain.getSegment(i).getJoint().getName() for i in range(chain.getNrOfSegments())
                 if chain.getSegment(i).getJoint().getType() != kdl.Joint.Fixed]
        q = kdl.JntArray(len(names))
        for k, n in enumerate(names):
            v = values[n]
            q[k] = v / 1000 if self.types[n] == "prismatic" else math.radians(v)
        f = kdl.Frame()
        kdl.ChainFkSolverPos_recursive(chain).JntToCart(q, f)
        return f


def tool_frames(path):
    """(time in ns, tool number) of every PLC_ToolState frame (id 0x510, ActiveTool bits 0-15)."""
    out = []
    with open(path) as f:
        lines = f.readlines()
    for line in lines:
        m = re.match(r"\((\d+)\.(\d{6})\) \S+ 510#([0-9A-F]+)", line)
        if m:
            data = bytes.fromhex(m.group(3))
            out.append((int(m.group(1)) * 10**9 + int(m.group(2)) * 1000, data[0] | data[1] << 8))
    return out


class ToolsAgainstKdl(unittest.TestCase):
    def test_every_pose_of_a_recording_with_tool_changes(self):
        with open(MACHINE) as f:
            machine = json.load(f)
        table = read_table(os.path.join(os.path.dirname(MACHINE), machine["tools"]["table"]))
        trees = {n: Tree(machine, off) for n, off in table.items()}
        changes = tool_frames(RECORDING)
        self.assertGreater(len(changes), 100)
        self.assertEqual(sorted({n for _, n in changes}), [1, 2, 7])
        out = subprocess.run([TOOLPOSE, "replay", RECORDING, "--machine", MACHINE],
                             capture_output=True, text=True, check=True).stdout.splitlines()
        self.assertEqual(len(out), 1501)
        seen = set()
        for line in out:
            pose = json.loads(line)
            t = pose["timestamp_ns"]
            expected = [n for when, n in changes if when <= t][-1]
            self.assertEqual(pose["tool"]["number"], expected, pose["sequence"])
            self.assertTrue(pose["tool"]["known"])
            self.assertTrue(pose["valid"])
            seen.add(expected)
            values = {n: j["value"] for n, j in pose["joints"].items()}
            tree = trees[expected]
            f = tree.root_to(machine["reference_frame"], values).Inverse() * \
                tree.root_to(machine["tools"]["tip_frame"], values)
            for i in range(3):
                self.assertAlmostEqual(pose["position"][i], f.p[i] * 1000, delta=1e-9)
                for c in range(3):
                    self.assertAlmostEqual(pose["rotation_matrix"][i][c], f.M[i, c], delta=1e-12)
        self.assertEqual(seen, {1, 2, 7})

    def test_the_tip_stays_on_the_helix_across_tool_changes(self):
        # sim's tool centre point control compensates each new tool's length: the tip, relative
        # to the spindle, stays on a helix of radius 40 whatever the tool.
        out = subprocess.run([TOOLPOSE, "replay", RECORDING, "--machine", MACHINE],
                             capture_output=True, text=True, check=True).stdout.splitlines()
        for line in out[1:]:
            p = json.loads(line)["position"]
            self.assertAlmostEqual(math.hypot(p[0], p[1]), 40, delta=1e-3)


if __name__ == "__main__":
    unittest.main()
