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

import shutil
import signal

from harness import TOOLPOSE, Service, data, replay_jsonl, toolposed_fails
from mqtt_test import metric
from pg import Cluster

CIRCLE = data("examples/recordings/circle.log")
TOOL_CHANGES = data("examples/recordings/mill-turn-5axis-tool-change.log")
FIVE_AXIS = data("examples/machines/mill-turn-5axis.json")

COLUMNS = "sequence, time, timestamp_ns, x, y, z, qw, qx, qy, qz, feed, valid, skew_ns, tool, joints"


def replay(*args):
    return subprocess.run([TOOLPOSE, "replay", *args], capture_output=True, text=True, timeout=120)


# The schema as toolpose wrote it at version 1 (its first historian), for the migration test.
SCHEMA_V1 = """
CREATE TABLE toolpose_schema (version integer NOT NULL);
CREATE TABLE toolpose_runs (run uuid PRIMARY KEY, machine text NOT NULL, started timestamptz NOT NULL,
  version text NOT NULL, label text, machine_document jsonb);
CREATE INDEX toolpose_runs_machine ON toolpose_runs (machine, started);
CREATE TABLE toolpose_poses (run uuid NOT NULL REFERENCES toolpose_runs (run), sequence bigint NOT NULL,
  time timestamptz NOT NULL, timestamp_ns bigint NOT NULL, x double precision, y double precision,
  z double precision, qw double precision, qx double precision, qy double precision, qz double precision,
  feed double precision, valid boolean NOT NULL, skew_ns bigint, tool integer, joints jsonb NOT NULL,
  PRIMARY KEY (run, sequence, time)) PARTITION BY RANGE (time);
CREATE INDEX toolpose_poses_run_time ON toolpose_poses (run, time);
CREATE INDEX toolpose_poses_time ON toolpose_poses (time);
INSERT INTO toolpose_schema VALUES (1);
"""


def shifted(path, start):
    """The recording moved in time so that it starts at `start` (Unix seconds): a temp file."""
    with open(path) as f:
        lines = f.read().splitlines()
    first = float(lines[0].split()[0].strip("()"))
    moved = tempfile.NamedTemporaryFile("w", suffix=".log", delete=False)
    for line in lines:
        t, rest = line.split(" ", 1)
        moved.write(f"({float(t.strip('()')) - first + start:.6f}) {rest}\n")
    moved.close()
    return moved.name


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
        moved = shifted(CIRCLE, 1765065600 - 3)  # 2025-12-07T00:00:00Z - 3 s
        self.addCleanup(os.unlink, moved)
        r = replay(moved, "--postgres", self.pg.conninfo)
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


class Tls(unittest.TestCase):
    """sslmode as libpq has it: a server with ssl on, its certificate checked or refused."""

    def test_sslmode_verify_full_checks_the_servers_certificate(self):
        from tls_test import Pki
        pki = Pki()
        self.addCleanup(pki.close)
        pg = Cluster(tls=pki.issue("db"))
        self.addCleanup(pg.close)
        tcp = f"host=localhost port={pg.port} dbname=postgres user=postgres sslmode=verify-full"
        r = replay(CIRCLE, "--postgres", f"{tcp} sslrootcert={pki.path('ca.pem')}")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(pg.sql(f"SELECT count(*) FROM toolpose_poses WHERE run = '{r.stdout.strip()}'"), [["1201"]])
        r = replay(CIRCLE, "--postgres", f"{tcp} sslrootcert={pki.path('other-ca.pem')}")
        self.assertEqual(r.returncode, 1)
        self.assertIn(f"cannot connect to PostgreSQL (host=localhost port={pg.port} dbname=postgres user=postgres)",
                      r.stderr)
        self.assertIn("certificate verify failed", r.stderr)
        # The name checked is the host's, wherever hostaddr points.
        r = replay(CIRCLE, "--postgres", f"host=db.plant hostaddr=127.0.0.1 port={pg.port} dbname=postgres "
                                         f"user=postgres sslmode=verify-full sslrootcert={pki.path('ca.pem')}")
        self.assertEqual(r.returncode, 1)
        self.assertIn('does not match host name "db.plant"', r.stderr)


class Schema(unittest.TestCase):
    """The schema: made, migrated from version 1 with its poses kept, the indexes the two
    questions of docs/interface.md use."""

    def setUp(self):
        self.pg = Cluster()

    def tearDown(self):
        self.pg.close()

    def test_a_version_1_database_is_migrated_and_keeps_its_poses(self):
        self.pg.sql(SCHEMA_V1)
        self.pg.sql("CREATE TABLE toolpose_poses_20251206 PARTITION OF toolpose_poses "
                    "FOR VALUES FROM ('2025-12-06') TO ('2025-12-07')")
        old = "6f1c1a52-8d7e-4b39-9a43-2f0c6d1e9b10"
        self.pg.sql(f"INSERT INTO toolpose_runs VALUES ('{old}', 'mill-turn-xyc', now(), 'toolpose 0.3', 'old', '{{}}')")
        self.pg.sql(f"INSERT INTO toolpose_poses SELECT '{old}', s, '2025-12-06T05:00:00Z'::timestamptz + s * "
                    "interval '1 ms', 0, 1, 2, 3, 1, 0, 0, 0, NULL, true, 0, NULL, '{\"X\": 1}' "
                    "FROM generate_series(1, 50) s")
        r = replay(CIRCLE, "--postgres", self.pg.conninfo)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("replay: the toolpose schema was migrated from version 1 to 2", r.stderr)
        self.assertEqual(self.pg.sql("SELECT version FROM toolpose_schema"), [["2"]])
        # Version 2: no foreign key, the primary key (run, time, sequence), BRIN on time.
        self.assertEqual(self.pg.sql("SELECT count(*) FROM pg_constraint WHERE contype = 'f' "
                                     "AND conrelid = 'toolpose_poses'::regclass"), [["0"]])
        self.assertEqual(self.pg.sql("SELECT pg_get_constraintdef(oid) FROM pg_constraint WHERE contype = 'p' "
                                     "AND conrelid = 'toolpose_poses'::regclass"),
                         [["PRIMARY KEY (run, \"time\", sequence)"]])
        self.assertEqual(self.pg.sql("SELECT indexdef FROM pg_indexes WHERE indexname = 'toolpose_poses_time'"),
                         [["CREATE INDEX toolpose_poses_time ON ONLY public.toolpose_poses USING brin (\"time\") "
                           "WITH (autosummarize='on')"]])
        self.assertEqual(self.pg.sql("SELECT count(*) FROM pg_indexes WHERE indexname = 'toolpose_poses_run_time'"),
                         [["0"]])
        # The old run's poses are there, and the new one's beside them.
        self.assertEqual(self.pg.sql(f"SELECT count(*), max(sequence) FROM toolpose_poses WHERE run = '{old}'"),
                         [["50", "50"]])
        self.assertEqual(self.pg.sql(f"SELECT count(*) FROM toolpose_poses WHERE run = '{r.stdout.strip()}'"),
                         [["1201"]])
        # A second start finds version 2: nothing to migrate.
        again = replay(CIRCLE, "--postgres", self.pg.conninfo)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertNotIn("migrated", again.stderr)

    def test_the_two_questions_use_the_indexes(self):
        for _ in range(3):
            self.assertEqual(replay(CIRCLE, "--postgres", self.pg.conninfo).returncode, 0)
        self.pg.sql("ANALYZE")
        [[run]] = self.pg.sql("SELECT run FROM toolpose_runs LIMIT 1")
        plan = "\n".join(r[0] for r in self.pg.sql(
            "SET enable_seqscan = off; EXPLAIN SELECT * FROM toolpose_poses WHERE run = "
            f"'{run}' AND time BETWEEN '2025-12-06T05:46:41Z' AND '2025-12-06T05:46:42Z'"))
        self.assertIn("toolpose_poses_20251206_pkey", plan)
        plan = "\n".join(r[0] for r in self.pg.sql(
            "SET enable_seqscan = off; EXPLAIN SELECT p.* FROM toolpose_poses p JOIN toolpose_runs r USING (run) "
            "WHERE r.machine = 'mill-turn-xyc' AND p.time > '2025-12-06T05:46:44Z'"))
        self.assertRegex(plan, r"toolpose_poses_20251206_(pkey|time_idx)")


class WithCluster(unittest.TestCase):
    """A cluster of the test's own for each test, and the sink's /healthz member."""

    def setUp(self):
        self.pg = Cluster()

    def tearDown(self):
        self.pg.close()

    def health(self, svc):
        return svc.json("/healthz")[1]["postgres"]

    def poses_of(self, run):
        return [int(r[0]) for r in self.pg.sql(f"SELECT sequence FROM toolpose_poses WHERE run = '{run}' "
                                                 "ORDER BY sequence")]


class Live(WithCluster):
    """toolposed --postgres: the poses of a service as one run, the database going away and
    coming back, the stop."""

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
            time.sleep(3)  # the window the rate is counted over, not a wait for a condition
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

    def test_a_database_restart_with_a_spool_loses_no_pose(self):
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        svc = Service("--replay", CIRCLE, "--rate", "1", "--loop", "--postgres", self.pg.conninfo,
                      "--postgres-rate-hz", "0", "--postgres-spool", spool)
        try:
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") >= 200, 20))
            self.pg.stop()
            self.assertTrue(svc.wait_for(lambda: self.health(svc)["spooled_poses"] >= 400, 20))
            self.assertEqual(self.health(svc)["state"], "disconnected")
            self.assertGreater(metric(svc, "toolpose_postgres_spool_bytes"), 0)
            self.assertTrue(any(f.endswith(".spool") for f in os.listdir(spool)))
            self.pg.start()
            self.assertTrue(svc.wait_for(lambda: self.health(svc)["state"] == "connected"
                                         and self.health(svc)["spooled_bytes"] == 0, 40))
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") >= 1000, 20))
            run = self.health(svc)["run"]
            for reason in ("unreachable", "refused", "history", "spool_full", "spool_error"):
                self.assertEqual(metric(svc, f'toolpose_postgres_rows_dropped_total{{reason="{reason}"}}'), 0,
                                 reason)
            [[newest]] = self.pg.sql("SELECT max(sequence) FROM toolpose_poses")
        finally:
            self.assertEqual(svc.stop(), 0)
        seqs = self.poses_of(run)
        self.assertEqual(seqs, list(range(seqs[0], seqs[-1] + 1)))  # no gap, no double
        self.assertEqual(seqs[0], 1)
        self.assertGreaterEqual(seqs[-1], int(newest))
        self.assertEqual([f for f in os.listdir(spool) if f.endswith(".spool")], [])
        self.assertIn("PostgreSQL: writing to", svc.proc_stderr)

    def test_kill_9_loses_at_most_the_last_second_and_the_next_start_writes_the_spool(self):
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        args = ("--postgres", self.pg.conninfo, "--postgres-rate-hz", "0", "--postgres-spool", spool)
        first = Service("--replay", CIRCLE, "--rate", "1", "--loop", *args)
        try:
            self.assertTrue(first.wait_for(lambda: metric(first, "toolpose_postgres_rows_written_total") >= 200,
                                           20))
            run = self.health(first)["run"]
            self.pg.stop()
            self.assertTrue(first.wait_for(lambda: self.health(first)["spooled_poses"] >= 400, 20))
            last = first.json("/api/v1/pose")[1]["sequence"]
        finally:
            self.assertEqual(first.stop(signal.SIGKILL), -signal.SIGKILL)
        self.pg.start()
        second = Service("--replay", CIRCLE, "--rate", "0", *args)
        try:
            self.assertTrue(second.wait_for(lambda: self.health(second)["spooled_bytes"] == 0
                                            and self.health(second)["state"] == "connected", 40))
        finally:
            self.assertEqual(second.stop(), 0)
        self.assertRegex(second.proc_stderr, r"PostgreSQL spool .*: \d+ segments with \d+ poses from an earlier "
                                             r"run, \d+ bytes, to be written first")
        seqs = self.poses_of(run)
        self.assertEqual(seqs, list(range(1, seqs[-1] + 1)))
        # circle.log forms 200 poses a second; what was not a second old at the kill may be lost.
        self.assertGreaterEqual(seqs[-1], last - 250)
        self.assertEqual(len(self.pg.sql("SELECT run FROM toolpose_runs")), 2)

    def test_a_database_away_from_the_start_and_a_torn_record(self):
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        self.pg.stop()
        args = ("--postgres", self.pg.conninfo, "--postgres-rate-hz", "0", "--postgres-spool", spool)
        first = Service("--replay", CIRCLE, "--rate", "1", *args)  # 6 s: a batch (record) a second
        try:
            self.assertTrue(first.wait_for(lambda: self.health(first)["spooled_poses"] == 1201, 20))
            run = self.health(first)["run"]
        finally:
            self.assertEqual(first.stop(), 0)
        [segment] = [f for f in os.listdir(spool) if f.endswith(".spool")]
        path = os.path.join(spool, segment)
        os.truncate(path, os.path.getsize(path) - 5)  # power lost while the last record was written
        with open(os.path.join(spool, "README"), "w") as f:
            f.write("a file of the user's\n")
        self.pg.start()
        second = Service("--replay", CIRCLE, "--rate", "0", *args)
        try:
            self.assertTrue(second.wait_for(lambda: self.health(second)["spooled_bytes"] == 0, 40))
            self.assertEqual(metric(second, "toolpose_postgres_spool_torn_records_total"), 1)
        finally:
            self.assertEqual(second.stop(), 0)
        self.assertIn("segments end in a torn record", second.proc_stderr)
        self.assertIn("README is not a spool segment; left alone", second.proc_stderr)
        self.assertTrue(os.path.exists(os.path.join(spool, "README")))
        seqs = self.poses_of(run)
        self.assertGreater(len(seqs), 0)
        self.assertEqual(seqs, list(range(1, len(seqs) + 1)))  # the whole records, from the first
        self.assertLess(len(seqs), 1201)  # the torn one is not
        # The run's row came from the spool.
        self.assertEqual(self.pg.sql(f"SELECT label FROM toolpose_runs WHERE run = '{run}'"), [["toolposed"]])

    def test_the_spool_bound_drops_the_oldest_poses_and_counts_them(self):
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        self.pg.stop()
        # 2000 poses a second into a 1 MiB spool (segments of 128 KiB): full within seconds.
        svc = Service("--replay", CIRCLE, "--rate", "10", "--loop", "--postgres", self.pg.conninfo,
                      "--postgres-rate-hz", "0", "--postgres-spool", spool, "--postgres-spool-max", "1MiB")
        full = 'toolpose_postgres_rows_dropped_total{reason="spool_full"}'
        try:
            run = self.health(svc)["run"]
            self.assertTrue(svc.wait_for(lambda: metric(svc, full) > 0, 30))
            h = self.health(svc)
            self.assertLessEqual(h["spooled_bytes"], 1 << 20)
            on_disk = sum(os.path.getsize(os.path.join(spool, f)) for f in os.listdir(spool) if f.endswith(".spool"))
            self.assertLessEqual(on_disk, 1 << 20)
            self.pg.start()
            self.assertTrue(svc.wait_for(lambda: self.health(svc)["state"] == "connected"
                                         and self.health(svc)["spooled_bytes"] == 0, 40))
            dropped = metric(svc, full)
        finally:
            self.assertEqual(svc.stop(), 0)
        seqs = self.poses_of(run)
        # The oldest went (while the oldest segment is being written back, the next oldest goes
        # instead), and every pose up to the last stored one is stored or counted, none both.
        self.assertGreater(seqs[0], 1)
        self.assertEqual(len(set(seqs)), len(seqs))
        self.assertEqual(len(seqs) + dropped, seqs[-1])

    def test_retention_drops_old_days_and_the_next_day_is_made_ahead(self):
        old = shifted(CIRCLE, time.time() - 10 * 86400)
        today = shifted(CIRCLE, time.time() - 60)
        self.addCleanup(os.unlink, old)
        self.addCleanup(os.unlink, today)
        for f in (old, today):
            self.assertEqual(replay(f, "--postgres", self.pg.conninfo).returncode, 0)
        day = lambda t: "toolpose_poses_" + time.strftime("%Y%m%d", time.gmtime(t))
        parts = lambda: [r[0] for r in self.pg.sql(
            "SELECT relname FROM pg_class WHERE relname LIKE 'toolpose_poses_2%' AND relkind = 'r' ORDER BY 1")]
        self.assertIn(day(time.time() - 10 * 86400), parts())
        svc = Service("--replay", CIRCLE, "--rate", "0", "--postgres", self.pg.conninfo,
                      "--postgres-retention-days", "3")
        try:
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_partitions_dropped_total") >= 1, 20))
        finally:
            svc.stop()
        kept = parts()
        self.assertNotIn(day(time.time() - 10 * 86400), kept)
        self.assertIn(day(time.time()), kept)
        self.assertIn(day(time.time() + 86400), kept)  # tomorrow's, made ahead
        self.assertIn(f"PostgreSQL: dropped partition {day(time.time() - 10 * 86400)} (older than 3 days)",
                      svc.proc_stderr)

    def test_the_spool_options(self):
        r = toolposed_fails("--replay", CIRCLE, "--postgres-spool", "/tmp/x")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--postgres-spool requires --postgres", r.stderr)
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        base = ("--replay", CIRCLE, "--postgres", self.pg.conninfo)
        for bad in ("1000", "1KiB", "lots"):
            r = toolposed_fails(*base, "--postgres-spool", spool, "--postgres-spool-max", bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("--postgres-spool-max", r.stderr)
        r = toolposed_fails(*base, "--postgres-spool-max", "1GiB")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--postgres-spool-max requires --postgres-spool", r.stderr)
        for bad in ("0", "-1", "x"):
            r = toolposed_fails(*base, "--postgres-retention-days", bad)
            self.assertEqual(r.returncode, 2, bad)
        # A directory that cannot be one, and a spool in use.
        blocker = os.path.join(spool, "file")
        open(blocker, "w").close()
        r = toolposed_fails(*base, "--postgres-spool", os.path.join(blocker, "spool"))
        self.assertEqual(r.returncode, 1)
        self.assertIn(f"--postgres-spool {blocker}/spool: ", r.stderr)
        svc = Service(*base, "--postgres-spool", spool, "--postgres-spool-max", "64MiB")
        try:
            r = toolposed_fails(*base, "--postgres-spool", spool)
            self.assertEqual(r.returncode, 1)
            self.assertIn(f"--postgres-spool {spool}: another toolposed spools there", r.stderr)
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_a_password_in_the_string_is_refused(self):
        with self.assertRaises(RuntimeError) as e:
            Service("--replay", CIRCLE, "--postgres", self.pg.conninfo + " password=hunter2")
        self.assertIn("--postgres: the connection string holds a password", str(e.exception))
        self.assertNotIn("hunter2", str(e.exception))


if __name__ == "__main__":
    unittest.main()


class Transient(WithCluster):
    """Errors a retry cures keep the batch (docs/interface.md, "Running unattended"): a database
    that turns read-only and back, a lock another session holds past lock_timeout, a role that
    may not create the schema (each retry used to leak a connection)."""

    def every_pose_stored(self, svc, spool):
        """The replay (1201 poses, once) has ended and every pose is in the table, none dropped."""
        self.assertTrue(svc.wait_for(lambda: svc.json("/healthz")[1]["source"]["state"] == "finished", 60))
        self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") == 1201, 60),
                        metric(svc, "toolpose_postgres_rows_written_total"))
        for reason in ("unreachable", "refused", "history", "spool_full", "spool_error"):
            self.assertEqual(metric(svc, f'toolpose_postgres_rows_dropped_total{{reason="{reason}"}}'), 0, reason)
        run = self.health(svc)["run"]
        self.assertEqual(self.poses_of(run), list(range(1, 1202)))
        if spool:
            self.assertEqual([f for f in os.listdir(spool) if f.endswith((".spool", ".refused"))], [])

    def read_only(self, on):
        self.pg.sql(f"ALTER SYSTEM SET default_transaction_read_only = {'on' if on else 'off'}")
        self.pg.sql("SELECT pg_reload_conf()")

    def test_a_database_that_turns_read_only_and_back_loses_nothing(self):
        for with_spool in (True, False):
            with self.subTest(spool=with_spool):
                self.pg.sql("DROP TABLE IF EXISTS toolpose_poses, toolpose_runs, toolpose_schema CASCADE")
                spool = tempfile.mkdtemp(prefix="toolpose-spool-") if with_spool else None
                if spool:
                    self.addCleanup(shutil.rmtree, spool, True)
                svc = Service("--replay", CIRCLE, "--rate", "1", "--postgres", self.pg.conninfo,
                              "--postgres-rate-hz", "0", *(["--postgres-spool", spool] if spool else []))
                try:
                    self.assertTrue(svc.wait_for(
                        lambda: metric(svc, "toolpose_postgres_rows_written_total") >= 100, 20))
                    self.read_only(True)
                    # A batch is refused by the read-only database, and is kept.
                    self.assertTrue(svc.wait_for(
                        lambda: metric(svc, "toolpose_postgres_transient_errors_total") > 0, 20))
                    self.read_only(False)
                    self.every_pose_stored(svc, spool)
                finally:
                    self.assertEqual(svc.stop(), 0)
                self.assertIn("read-only transaction", svc.proc_stderr)

    def test_a_lock_held_past_lock_timeout_loses_nothing(self):
        spool = tempfile.mkdtemp(prefix="toolpose-spool-")
        self.addCleanup(shutil.rmtree, spool, True)
        svc = Service("--replay", CIRCLE, "--rate", "1", "--postgres", self.pg.conninfo,
                      "--postgres-rate-hz", "0", "--postgres-spool", spool)
        try:
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_postgres_rows_written_total") >= 100, 20))
            # Another session holds the table for longer than the sink's lock_timeout (5 s).
            holder = subprocess.Popen(["psql", "-X", "-q", "-d", self.pg.conninfo, "-c",
                                       "BEGIN; LOCK TABLE toolpose_poses IN ACCESS EXCLUSIVE MODE; "
                                       "SELECT pg_sleep(7); COMMIT;"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            self.assertEqual(holder.wait(timeout=30), 0)
            self.every_pose_stored(svc, spool)
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertIn("lock timeout", svc.proc_stderr)

    def test_a_schema_the_role_may_not_create_leaks_no_connection(self):
        self.pg.sql("CREATE ROLE lowly LOGIN")
        self.pg.sql("REVOKE CREATE ON SCHEMA public FROM PUBLIC")
        conninfo = self.pg.conninfo.replace("user=postgres", "user=lowly")
        svc = Service("--demo", "--postgres", conninfo)
        try:
            self.assertTrue(svc.wait_for(lambda: "permission denied" in json.dumps(self.health(svc)) or
                                         metric(svc, 'toolpose_postgres_rows_dropped_total{reason="unreachable"}') > 0,
                                         20))

            def backends():
                return int(self.pg.sql("SELECT count(*) FROM pg_stat_activity WHERE usename = 'lowly'")[0][0])
            # Retries go on with the backoff (1 s, 2 s, 4 s ...): over 8 s at least three; none
            # leaves its backend behind.
            time.sleep(8)  # a window of retries, not a wait for a condition
            self.assertLessEqual(backends(), 1)
        finally:
            self.assertEqual(svc.stop(), 0)
        self.assertIn("permission denied for schema public", svc.proc_stderr)
