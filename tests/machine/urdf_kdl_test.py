"""URDF machines against KDL (Debian's python3-pykdl), the kinematics library ROS builds from the
same files: each fixture's tree is built the way kdl_parser builds it (a segment per joint, the
joint's origin as the segment's tip frame, revolute and continuous joints as rotations about the
origin-rotated axis, prismatic as translations, mimic joints set from their masters), and
`toolpose fk --machine FILE.urdf` must give the same pose of every frame pair — and, from the root
link, the same Jacobian (KDL's ChainJntToJacSolver) — to 1e-9 at random joint values."""
import json
import math
import os
import random
import subprocess
import unittest
import xml.etree.ElementTree as ET

import PyKDL as kdl

TOOLPOSE = os.environ["TOOLPOSE"]
DATA = os.path.join(os.environ["TOOLPOSE_SOURCE_DIR"], "tests/data/urdf")


def floats(text, default):
    return [float(v) for v in text.split()] if text else default


class Robot:
    """The URDF as kdl_parser sees it, and a KDL tree built from it."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.joints = {}
        for j in root.findall("joint"):
            origin = j.find("origin")
            xyz = floats(origin.get("xyz") if origin is not None else None, [0, 0, 0])
            rpy = floats(origin.get("rpy") if origin is not None else None, [0, 0, 0])
            axis_el = j.find("axis")
            axis = floats(axis_el.get("xyz") if axis_el is not None else None, [1, 0, 0])
            limit = j.find("limit")
            mimic = j.find("mimic")
            self.joints[j.get("name")] = {
                "type": j.get("type"), "parent": j.find("parent").get("link"),
                "child": j.find("child").get("link"), "xyz": xyz, "rpy": rpy, "axis": axis,
                "limit": (float(limit.get("lower", 0)), float(limit.get("upper", 0))) if limit is not None else None,
                "mimic": (mimic.get("joint"), float(mimic.get("multiplier", 1)), float(mimic.get("offset", 0)))
                if mimic is not None else None}
        children = {j["child"] for j in self.joints.values()}
        links = [l.get("name") for l in root.findall("link")]
        self.root = next(l for l in links if l not in children)
        self.links = links
        self.tree = kdl.Tree(self.root)
        self._add(self.root)

    def _add(self, link):
        for name, j in sorted(self.joints.items()):
            if j["parent"] != link:
                continue
            f = kdl.Frame(kdl.Rotation.RPY(*j["rpy"]), kdl.Vector(*j["xyz"]))
            norm = math.sqrt(sum(a * a for a in j["axis"]))
            axis = kdl.Vector(*[a / norm for a in j["axis"]])
            if j["type"] in ("revolute", "continuous"):
                joint = kdl.Joint(name, f.p, f.M * axis, kdl.Joint.RotAxis)
            elif j["type"] == "prismatic":
                joint = kdl.Joint(name, f.p, f.M * axis, kdl.Joint.TransAxis)
            else:
                joint = kdl.Joint(name, kdl.Joint.Fixed)
            self.tree.addSegment(kdl.Segment(j["child"], joint, f), link)
            self._add(j["child"])

    def movable(self):
        return [n for n, j in self.joints.items() if j["type"] != "fixed" and not j["mimic"]]

    def si(self, values):
        """Every joint's value in metres and radians, mimic joints from their masters."""
        q = dict(values)
        for n, j in self.joints.items():
            if j["mimic"]:
                master, mult, offset = j["mimic"]
                q[n] = mult * q[master] + offset
        return q

    def chain(self, link):
        return self.tree.getChain(self.root, link)

    def root_to(self, link, q):
        chain = self.chain(link)
        arr = kdl.JntArray(chain.getNrOfJoints())
        k = 0
        for i in range(chain.getNrOfSegments()):
            jnt = chain.getSegment(i).getJoint()
            if jnt.getType() != kdl.Joint.Fixed:
                arr[k] = q[jnt.getName()]
                k += 1
        f = kdl.Frame()
        kdl.ChainFkSolverPos_recursive(chain).JntToCart(arr, f)
        return f

    def jacobian(self, link, q):
        chain = self.chain(link)
        names = [chain.getSegment(i).getJoint().getName() for i in range(chain.getNrOfSegments())
                 if chain.getSegment(i).getJoint().getType() != kdl.Joint.Fixed]
        arr = kdl.JntArray(len(names))
        for k, n in enumerate(names):
            arr[k] = q[n]
        J = kdl.Jacobian(len(names))
        kdl.ChainJntToJacSolver(chain).JntToJac(arr, J)
        return {n: [J[r, k] for r in range(6)] for k, n in enumerate(names)}


def fk(path, reference, tool, values_interface, jacobian=False):
    args = [TOOLPOSE, "fk", "--machine", path, "--reference", reference, "--tool", tool]
    if jacobian:
        args.append("--jacobian")
    args += [f"{n}={v!r}" for n, v in values_interface.items()]
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode != 0:
        raise AssertionError(out.stderr)
    return json.loads(out.stdout)


class UrdfAgainstKdl(unittest.TestCase):
    def check(self, fixture, pairs, jacobian_tools, trials=12):
        path = os.path.join(DATA, fixture)
        robot = Robot(path)
        rng = random.Random(fixture)
        for _ in range(trials):
            values = {}
            for n in robot.movable():
                lo, hi = robot.joints[n]["limit"] or (-math.pi, math.pi)
                values[n] = rng.uniform(lo, hi)
            q = robot.si(values)
            interface = {n: v * 1000 if robot.joints[n]["type"] == "prismatic" else math.degrees(v)
                         for n, v in values.items()}
            for reference, tool in pairs:
                f = robot.root_to(reference, q).Inverse() * robot.root_to(tool, q)
                got = fk(path, reference, tool, interface)
                for i in range(3):
                    self.assertAlmostEqual(got["position"][i], f.p[i] * 1000, delta=1e-9,
                                           msg=f"{fixture} {reference}->{tool} position")
                    for c in range(3):
                        self.assertAlmostEqual(got["rotation_matrix"][i][c], f.M[i, c], delta=1e-9,
                                               msg=f"{fixture} {reference}->{tool} rotation")
            for tool in jacobian_tools:
                got = fk(path, robot.root, tool, interface, jacobian=True)["jacobian"]
                kdl_columns = robot.jacobian(tool, q)
                names = robot.movable()  # toolpose's values: the non-mimic movable joints
                order = json.loads(subprocess.run(
                    [TOOLPOSE, "fk", "--machine", path, "--tool", tool,
                     *[f"{n}={v!r}" for n, v in interface.items()]],
                    capture_output=True, text=True, check=True).stdout)["joints"]
                for k, n in enumerate(order):
                    column = [0.0] * 6
                    for joint, c in kdl_columns.items():
                        j = robot.joints[joint]
                        weight = 1.0 if joint == n else (j["mimic"][1] if j["mimic"] and j["mimic"][0] == n else 0.0)
                        column = [a + weight * b for a, b in zip(column, c)]
                    if robot.joints[n]["type"] == "prismatic":  # per mm/s: m/s → mm/s, rad → deg per mm
                        expected = column[:3] + [w * math.degrees(1) / 1000 for w in column[3:]]
                    else:  # per deg/s
                        expected = [v * 1000 * math.radians(1) for v in column[:3]] + column[3:]
                    for r in range(6):
                        self.assertAlmostEqual(got[r][k], expected[r], delta=1e-9,
                                               msg=f"{fixture} jacobian row {r} column {n}")
                self.assertEqual(sorted(order), sorted(names))

    def test_arm_with_fixed_and_revolute_joints_and_rpy_origins(self):
        self.check("arm.urdf", [("world", "tool0"), ("base_link", "flange"), ("tool0", "world"),
                                ("forearm_link", "shoulder_link")], ["tool0"])

    def test_mobile_base_with_continuous_wheels_and_a_prismatic_lift(self):
        self.check("mobile.urdf", [("base_footprint", "camera_link"), ("wheel_left_link", "camera_link"),
                                   ("caster_fork", "wheel_right_link"), ("lift_link", "base_footprint")],
                   ["camera_link", "caster_fork"])

    def test_mimic_fingers_follow_their_master(self):
        self.check("gripper.urdf", [("hand", "left_tip"), ("leftfinger", "rightfinger"), ("hand", "rightfinger")],
                   ["left_tip", "rightfinger"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
