"""Poses in a real PostgreSQL 15 (docs/interface.md, "PostgreSQL"), a cluster the test starts in a
temp dir: `toolpose replay --postgres` stores every pose of a recording as one run, equal to what
`replay --format jsonl` prints, in day partitions; the connection string's rules (no password,
nothing but host, port, database and user in messages); a schema newer than the program."""
import json
import os
import subprocess
import tempfile
import time
import unittest

from harness import TOOLPOSE, Service, data, replay_jsonl
from mqtt_test import metric
from pg import Cluster

CIRCLE = data("examples/recordings/circle.log")
TOOL_CHANGES = data("examples/recordings/mill-turn-5axis-tool-change.log")
FIVE_AXIS = data("examples/machines/mill-turn-5axis.json")

COLUMNS = "sequence, time, timestamp_ns, x, y, z, qw, qx, qy, qz, feed, valid, skew_ns, tool, joints"


def replay(*args):
    return subprocess.run([TOOLPOSE, "replay", *args], capture_output=True, text=True, timeout=120)


def iso(t):
    """psql's timestamptz (`2025-12-06 05:46:40.00024+00`) as the pose object's time."""
    date, clock = t.split(" ")
    clock = clock.removesuffix("+00")
    whole, _, frac = clock.partition(".")
    return f"{date}T{whole}.{frac.ljust(6, '0')}Z"


class Replay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.pg = Cluster()

    @classmethod
    def tearDownClass(cls):
        cls.pg.close()

    def stored(self, run):
        rows = self.pg.sql(f"SELECT {COLUMNS} FROM toolpose_poses WHERE run = '{run}' ORDER BY sequence")
        out = []
        for r in rows:
            num = lambda s: None if s == "" else float(s)
            out.append({"sequence": int(r[0]), "time": iso(r[1]), "timestamp_ns": int(r[2]),
                        "position": [float(r[3]), float(r[4]), float(r[5])],
                        "quaternion": [float(r[6]), float(r[7]), float(r[8]), float(r[9])], "feed": num(r[10]),
                        "valid": r[11] == "t", "skew_ns": int(r[12]), "tool": None if r[13] == "" else int(r[13]),
                        "joints": json.loads(r[14])})
        return out

    def test_every_pose_of_a_recording_is_stored_as_the_replay_prints_it(self):
        r = replay(CIRCLE, "--postgres", self.pg.conninfo)
        self.assertEqual(r.returncode, 0, r.stderr)
        run = r.stdout.strip()
        self.assertRegex(run, r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")
        self.assertIn(f"1201 poses stored as run {run}", r.stderr)
        expected = replay_jsonl(CIRCLE)
        stored = self.stored(run)
        self.assertEqual(len(stored), len(expected))
        for got, pose in zip(stored, expected):
            self.assertEqual(got["sequence"], pose["sequence"])
            self.assertEqual(got["time"], pose["time"])
            self.assertEqual(got["timestamp_ns"], pose["timestamp_ns"])
            self.assertEqual(got["position"], pose["position"])  # exact: shortest round trip
            self.assertEqual(got["quaternion"], pose["quaternion"])
            self.assertEqual(got["feed"], pose["velocity"]["feed"] if pose["velocity"] else None)
            self.assertEqual(got["valid"], pose["valid"])
            self.assertEqual(got["skew_ns"], pose["skew_ns"])
            self.assertEqual(got["joints"], {k: v["value"] for k, v in pose["joints"].items()})
            self.assertIsNone(got["tool"])  # the machine has no tools
        # The run's row.
        [[machine, version, label, name]] = self.pg.sql(
            f"SELECT machine, version, label, machine_document->>'name' FROM toolpose_runs WHERE run = '{run}'")
        self.assertEqual((machine, label, name), ("mill-turn-xyc", "circle.log", "mill-turn-xyc"))
        self.assertTrue(version.startswith("toolpose "))
        # One partition a day: the recording's day.
        parts = self.pg.sql("SELECT relname FROM pg_class WHERE relname LIKE 'toolpose_poses_2%' ORDER BY 1")
        self.assertIn(["toolpose_poses_20251206"], parts)

    def test_the_tool_of_each_pose_and_the_run_label(self):
        r = replay(TOOL_CHANGES, "--machine", FIVE_AXIS, "--postgres", self.pg.conninfo, "--run-label", "part 4711")
        self.assertEqual(r.returncode, 0, r.stderr)
        run = r.stdout.strip()
        expected = replay_jsonl(TOOL_CHANGES, "--machine", FIVE_AXIS)
        stored = self.stored(run)
        self.assertEqual([s["tool"] for s in stored],
                         [p["tool"]["number"] if p["tool"] else None for p in expected])
        self.assertGreater(len({s["tool"] for s in stored}), 2)
        self.assertEqual(self.pg.sql(f"SELECT label FROM toolpose_runs WHERE run = '{run}'"), [["part 4711"]])

    def test_a_recording_across_midnight_fills_two_partitions(self):
        # circle.log moved so that it starts three seconds before midnight UTC.
        with open(CIRCLE) as f:
            lines = f.read().splitlines()
        first = float(lines[0].split()[0].strip("()"))
        shift = (1765065600 - 3) - first  # 2025-12-07T00:00:00Z - 3 s
        moved = tempfile.NamedTemporaryFile("w", suffix=".log", delete=False)
        for line in lines:
            t, rest = line.split(" ", 1)
            moved.write(f"({float(t.strip('()')) + shift:.6f}) {rest}\n")
        moved.close()
        self.addCleanup(os.unlink, moved.name)
        r = replay(moved.name, "--postgres", self.pg.conninfo)
        self.assertEqual(r.returncode, 0, r.stderr)
        run = r.stdout.strip()
        days = self.pg.sql(f"SELECT tableoid::regclass, count(*) FROM toolpose_poses WHERE run = '{run}' "
                           "GROUP BY 1 ORDER BY 1")
        self.assertEqual([d[0] for d in days], ["toolpose_poses_20251206", "toolpose_poses_20251207"])
        self.assertEqual(sum(int(d[1]) for d in days), 1201)

    def test_poses_without_a_time_are_not_stored_and_said(self):
        no_times = tempfile.NamedTemporaryFile("w", suffix=".log", delete=False)
        with open(CIRCLE) as f:  # candump's default output: no times
            for line in f.read().splitlines()[:300]:
                iface, frame = line.split()[1:3]
                can_id, payload = frame.split("#")
                octets = " ".join(payload[i:i + 2] for i in range(0, len(payload), 2))
                no_times.write(f"  {iface}  {can_id}   [{len(payload) // 2}]  {octets}\n")
        no_times.close()
        self.addCleanup(os.unlink, no_times.name)
        r = replay(no_times.name, "--postgres", self.pg.conninfo)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertRegex(r.stderr, r": (\d+) poses without a time were not stored")
        self.assertIn("0 poses stored as run", r.stderr)

    def test_connection_strings(self):
        r = replay(CIRCLE, "--postgres", self.pg.conninfo + " password=hunter2")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--postgres: the connection string holds a password; keep it in a passfile", r.stderr)
        self.assertNotIn("hunter2", r.stderr)
        r = replay(CIRCLE, "--postgres", "postgresql://postgres:hunter2@localhost/db")
        self.assertEqual(r.returncode, 2)
        self.assertNotIn("hunter2", r.stderr)
        r = replay(CIRCLE, "--postgres", "host=x port")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--postgres: not a connection string: ", r.stderr)
        # No server there: exit 1, and the message shows host, port, database and user only.
        r = replay(CIRCLE, "--postgres", f"host={self.pg.socket} port=1 dbname=db user=u application_name=secret-app")
        self.assertEqual(r.returncode, 1)
        self.assertIn(f"cannot connect to PostgreSQL (host={self.pg.socket} port=1 dbname=db user=u)", r.stderr)
        self.assertEqual(r.stdout, "")
        r = replay(CIRCLE, "--format", "csv", "--postgres", self.pg.conninfo)
        self.assertEqual(r.returncode, 2)

    def test_a_newer_schema_is_refused(self):
        other = Cluster()
        try:
            self.assertEqual(replay(CIRCLE, "--postgres", other.conninfo).returncode, 0)
            other.sql("UPDATE toolpose_schema SET version = 99")
            r = replay(CIRCLE, "--postgres", other.conninfo)
            self.assertEqual(r.returncode, 1)
            self.assertIn("the database's toolpose schema is version 99, newer than this toolpose's 2: upgrade "
                          "toolpose", r.stderr)
        finally:
            other.close()


class Live(unittest.TestCase):
    """toolposed --postgres: the poses of a service as one run, the database going away and
    coming back, the stop."""

    def setUp(self):
        self.pg = Cluster()

    def tearDown(self):
        self.pg.close()

    def health(self, svc):
        return svc.json("/healthz")[1]["postgres"]

    def test_every_pose_of_a_replay_and_the_clean_stop(self):
        svc = Service("--replay", CIRCLE, "--rate", "0", "--postgres", self.pg.conninfo, "--postgres-rate-hz", "0")
        try:
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") == 1201, 20))
            h = self.health(svc)
            self.assertEqual(h["state"], "connected")
            self.assertEqual(h["database"], self.pg.conninfo)
            run = h["run"]
        finally:
            self.assertEqual(svc.stop(), 0)
        [[machine, label]] = self.pg.sql(f"SELECT machine, label FROM toolpose_runs WHERE run = '{run}'")
        self.assertEqual((machine, label), ("mill-turn-xyc", "toolposed"))
        stored = self.pg.sql(f"SELECT sequence, timestamp_ns, x, y, z FROM toolpose_poses WHERE run = '{run}' "
                             "ORDER BY sequence")
        expected = replay_jsonl(CIRCLE)
        self.assertEqual([int(r[0]) for r in stored], [p["sequence"] for p in expected])
        self.assertEqual([int(r[1]) for r in stored], [p["timestamp_ns"] for p in expected])
        self.assertEqual([[float(v) for v in r[2:5]] for r in stored], [p["position"] for p in expected])
        self.assertIn(f"PostgreSQL: writing to {self.pg.conninfo} as run {run}", svc.proc_stderr)

    def test_the_rate_and_a_database_that_goes_away_and_comes_back(self):
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--postgres", self.pg.conninfo,
                      "--postgres-rate-hz", "20")
        try:
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") >= 20, 20))
            self.pg.stop()
            self.assertTrue(svc.wait_for(lambda: self.health(svc)["state"] == "disconnected", 20))
            self.assertEqual(svc.json("/healthz")[1]["status"], "degraded")
            self.assertTrue(svc.wait_for(
                lambda: metric(svc, 'toolpose_postgres_rows_dropped_total{reason="unreachable"}') > 0, 20))
            self.pg.start()
            self.assertTrue(svc.wait_for(lambda: self.health(svc)["state"] == "connected", 40))
            before = metric(svc, "toolpose_postgres_rows_written_total")
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") > before + 10,
                                         20))
            # The rate: 20 poses a second at most (batches are at most a second old).
            t0, n0 = time.time(), metric(svc, "toolpose_postgres_rows_written_total")
            time.sleep(3)
            t1, n1 = time.time(), metric(svc, "toolpose_postgres_rows_written_total")
            self.assertLessEqual(n1 - n0, 20 * (t1 - t0) + 20)
            self.assertGreaterEqual(n1 - n0, 20 * (t1 - t0) - 25)
            run = self.health(svc)["run"]
        finally:
            svc.stop()
        runs = self.pg.sql("SELECT count(*) FROM toolpose_runs")
        self.assertEqual(runs, [["1"]])  # the same run across the reconnect
        [[n]] = self.pg.sql(f"SELECT count(*) FROM toolpose_poses WHERE run = '{run}'")
        self.assertGreater(int(n), 30)

    def test_a_password_in_the_string_is_refused(self):
        with self.assertRaises(RuntimeError) as e:
            Service("--replay", CIRCLE, "--postgres", self.pg.conninfo + " password=hunter2")
        self.assertIn("--postgres: the connection string holds a password", str(e.exception))
        self.assertNotIn("hunter2", str(e.exception))


if __name__ == "__main__":
    unittest.main()
