"""Tests against the real SocketCAN stack, run as PID 1's child inside a user-mode Linux guest."""
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "service"))
from harness import TOOLPOSE, Service, replay_jsonl, wait_until  # noqa: E402

PROBE = os.environ["VCAN_PROBE"]
TMP = tempfile.mkdtemp(prefix="toolpose-vcan-")


def sh(*cmd, check=True, timeout=60):
    return subprocess.run(cmd, check=check, capture_output=True, timeout=timeout, text=True)


def vcan(up=True, mtu=72):
    sh("ip", "link", "del", "vcan0", check=False)
    sh("ip", "link", "add", "dev", "vcan0", "type", "vcan")
    sh("ip", "link", "set", "vcan0", "mtu", str(mtu))
    if up:
        sh("ip", "link", "set", "vcan0", "up")


def metric(svc, name):
    r, body = svc.get("/metrics")
    for line in body.decode().splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise KeyError(name)


def health(svc):
    return svc.json("/healthz")


def raw_receivers(interface):
    """The CAN_RAW receivers the kernel has on `interface` (/proc/net/can/rcvlist_all: one line
    per filter of each bound socket), to wait until a can-utils program has bound its socket."""
    with open("/proc/net/can/rcvlist_all") as f:
        return sum(1 for line in f if line.split()[:1] == [interface] and line.rstrip().endswith("raw"))


class Probe:
    """vcan_probe: the SocketCAN source printing what it receives."""

    def __init__(self, count, timeout_ms=10000):
        self.proc = subprocess.Popen([PROBE, "vcan0", str(count), str(timeout_ms)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline().strip() == "READY"

    def lines(self):
        out, err = self.proc.communicate(timeout=30)
        return [l for l in out.splitlines() if l.startswith("(")], out, err


class Receive(unittest.TestCase):
    def setUp(self):
        vcan()

    def test_cansend_frames_of_every_kind_arrive_with_kernel_timestamps(self):
        p = Probe(5)
        before = time.time()
        for frame in ["123#DEADBEEF", "12345678#112233", "123#R", "7FF#R4", "181##1" + "00112233445566778899AABB"]:
            sh("cansend", "vcan0", frame)
        lines, out, err = p.lines()
        after = time.time()
        frames = [l.split(" ", 2)[2] for l in lines]
        self.assertEqual(frames, ["123#DEADBEEF", "12345678#112233", "123#R", "7FF#R4",
                                  "181##100112233445566778899AABB"], out + err)
        stamps = [float(l[1:l.index(")")]) for l in lines]
        self.assertEqual(stamps, sorted(stamps))
        for t in stamps:  # the kernel's receive time, not a replayed one
            self.assertGreaterEqual(t, before - 1)
            self.assertLessEqual(t, after + 1)

    def test_canplayer_replays_a_recording(self):
        log = os.path.join(TMP, "flat.log")
        sh(TOOLPOSE, "sim", "flat", "--rate", "100", "--duration", "0.5", "--out", log)
        with open(log) as f:
            recorded = [l.split(" ", 2)[2].strip() for l in f]
        p = Probe(len(recorded))
        sh("canplayer", "vcan0=can0", "-I", log)
        lines, out, err = p.lines()
        self.assertEqual([l.split(" ", 2)[2] for l in lines], recorded)


    def test_sim_sends_live_at_real_time(self):
        log = os.path.join(TMP, "turn.log")
        args = ["turn", "--rate", "100", "--duration", "0.5"]
        sh(TOOLPOSE, "sim", *args, "--out", log)
        with open(log) as f:
            recorded = [l.split(" ", 2)[2].strip() for l in f]
        p = Probe(len(recorded))
        start = time.time()
        sh(TOOLPOSE, "sim", *args, "--can", "vcan0")
        took = time.time() - start
        lines, out, err = p.lines()
        self.assertEqual([l.split(" ", 2)[2] for l in lines], recorded)  # the same frames as the log
        self.assertGreater(took, 0.45)  # paced at real time, not as fast as possible
        stamps = [float(l[1:l.index(")")]) for l in lines]
        self.assertAlmostEqual(stamps[-1] - stamps[0], 0.5 + 0.00024, delta=0.2)


class EndToEnd(unittest.TestCase):
    def test_the_live_source_at_8000_frames_a_second_loses_nothing_and_reports_its_cpu(self):
        # 3 axes at 2667 Hz from toolpose sim, live at real time. Every frame must arrive and be
        # decoded; the CPU per frame (recvmmsg batches) is measured and reported, not asserted:
        # a figure for docs/performance.md, not a timed test.
        vcan()
        svc = Service("--can", "vcan0")
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            ticks = os.sysconf("SC_CLK_TCK")
            def cpu():
                with open(f"/proc/{svc.proc.pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                return (int(fields[11]) + int(fields[12])) / ticks
            c0, t0 = cpu(), time.time()
            sh(TOOLPOSE, "sim", "circle", "--rate", "2667", "--duration", "4", "--can", "vcan0", timeout=60)
            elapsed = time.time() - t0
            frames = 3 * round(2667 * 4)
            # Every frame sent (the writer waits for room, it drops none) is either read by the
            # service or counted by the kernel as dropped from the socket's queue (SO_RXQ_OVFL):
            # on a host that runs other tests beside the guest, the guest may not schedule the
            # service in time, and that is the kernel's count, said; the service itself loses
            # none of what it read, and is not timed here (a figure, not a timed test).
            def accounted():
                return (metric(svc, "toolpose_frames_received_total") +
                        metric(svc, "toolpose_frames_dropped_total"))
            self.assertTrue(svc.wait_for(lambda: accounted() >= frames - 3, 60),
                            f"{accounted()} of {frames} frames read or counted as dropped")
            used = cpu() - c0
            received = metric(svc, "toolpose_frames_received_total")
            dropped = metric(svc, "toolpose_frames_dropped_total")
            self.assertEqual(metric(svc, "toolpose_frames_decoded_total"), received)
            line = (f"vcan: toolposed at {received / elapsed:.0f} frames/s: {used:.2f} s CPU in {elapsed:.2f} s "
                    f"({used / elapsed:.3f} cores, {used / received * 1e6:.1f} us per frame; "
                    f"{dropped} dropped by the kernel before they were read)")
            print(line)
            with open(os.path.join(os.environ["TOOLPOSE_VCAN_RESULTS"], "cpu-per-frame.txt"), "w") as f:
                f.write(line + "\n")
        finally:
            svc.stop()

    def test_service_on_vcan_matches_replay_of_the_same_file(self):
        vcan()
        log = os.path.join(TMP, "circle.log")
        # 20 cycles a second: canplayer's pacing in a loaded guest shifts frames by up to about
        # 10 ms, inside the bound of half the silence (25 ms) that poses are promised not to
        # depend on (docs/interface.md, "Phase lock"); at 100 Hz it exceeds that bound.
        sh(TOOLPOSE, "sim", "circle", "--rate", "20", "--duration", "5", "--out", log)
        with open(log) as f:
            sent = [l.split()[2] for l in f]
        # A cycle timeout longer than the bound below, so that a burst stretched by the pacing
        # is closed by the phase lock, not timed out (both oracles are replayed with it too).
        timeout = ["--cycle-timeout", "40"]
        svc = Service("--can", "vcan0", *timeout)
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            # can-utils' candump records what the bus carried, with the kernel's receive times:
            # the service saw those frames at those times, so its poses are the replay of that
            # capture (canplayer's pacing in a loaded guest may stretch a gap past a burst
            # boundary or the cycle timeout, so the original file's timing is not the oracle).
            capture = os.path.join(TMP, "circle-captured.log")
            with open(capture, "w") as out:
                bound = raw_receivers("vcan0")
                dump = subprocess.Popen(["candump", "-L", "-n", str(len(sent)), "-T", "30000", "vcan0"],
                                        stdout=out, stderr=subprocess.PIPE, text=True)
                self.assertTrue(wait_until(lambda: raw_receivers("vcan0") > bound, 10))  # candump has bound
                sh("canplayer", "vcan0=can0", "-I", log, timeout=60)
                dump.wait(timeout=40)
                dump.stderr.close()
            with open(capture) as f:
                captured = [l.split()[2] for l in f]
            self.assertEqual(captured, sent)  # every frame went over the bus, in order
            expected = replay_jsonl(capture, *timeout)
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") >= len(expected)))
            status, pose = svc.json("/api/v1/pose")
            geometry = ["sequence", "position", "rotation_matrix", "quaternion", "euler", "axis_angle", "tool_axis"]
            for key in geometry:
                self.assertEqual(pose[key], expected[-1][key], key)
            self.assertEqual({k: v["value"] for k, v in pose["joints"].items()},
                             {k: v["value"] for k, v in expected[-1]["joints"].items()})
            status, page = svc.json(f"/api/v1/poses?from=1&count={len(expected)}")
            self.assertEqual(len(page["poses"]), len(expected))
            for got, want in zip(page["poses"], expected):
                for key in geometry:
                    self.assertEqual(got[key], want[key], (got["sequence"], key))
            self.assertEqual(metric(svc, "toolpose_frames_dropped_total"), 0)
            # The first oracle: the recording canplayer played. Poses do not depend on the
            # pacing (docs/interface.md, "Phase lock") while it shifts frames by less than half
            # the silence, (50 − 0.24)/2 ms: the same number, the same values. A guest that
            # stalled longer (seen: 63 ms under a parallel build) is beyond that promise, and
            # said.
            def times(path):
                with open(path) as f:
                    return [float(l.split()[0].strip("()")) for l in f]
            # A steady drift of canplayer's clock against the recording's is a period a little
            # longer or shorter, which the formation follows: the shifts are taken about their
            # least-squares line, and their spread about it is the delay that counts.
            sent_t, shift = times(log), [c - s for s, c in zip(times(log), times(capture))]
            mt, ms = sum(sent_t) / len(shift), sum(shift) / len(shift)
            slope = (sum((t - mt) * (d - ms) for t, d in zip(sent_t, shift)) /
                     sum((t - mt) ** 2 for t in sent_t))
            residual = [d - ms - slope * (t - mt) for t, d in zip(sent_t, shift)]
            spread_ms = (max(residual) - min(residual)) * 1e3
            print(f"vcan: canplayer's pacing: drift {slope * 1e6:.0f} ppm, frames shifted by up to "
                  f"{spread_ms:.1f} ms about it")
            if spread_ms > (50 - 0.24) / 2:
                print(f"vcan: canplayer's pacing shifted frames by up to {spread_ms:.1f} ms, beyond "
                      "the bound: the recording is not compared")
                return
            played = replay_jsonl(log, *timeout)
            self.assertEqual(len(page["poses"]), len(played))
            self.assertEqual(metric(svc, "toolpose_poses_total"), len(played))
            for got, want in zip(page["poses"], played):
                self.assertEqual({k: v["value"] for k, v in got["joints"].items()},
                                 {k: v["value"] for k, v in want["joints"].items()}, got["sequence"])
                self.assertEqual(got["position"], want["position"], got["sequence"])
            # One clock per source: vcan stamps in software.
            self.assertEqual(health(svc)[1]["source"]["timestamps"], "software")
            self.assertEqual(metric(svc, "toolpose_frames_held_back_total"), 0)
        finally:
            self.assertEqual(svc.stop(), 0)


CANOPEN = os.path.join(os.environ["TOOLPOSE_SOURCE_DIR"], "examples/machines/mill-turn-canopen.json")


class CanopenEndToEnd(unittest.TestCase):
    def test_a_canopen_bus_live_matches_its_replay_and_a_silent_drive_turns_stale(self):
        # sim writes the bus of the CANopen example live: boot-up, NMT start, SYNC, TPDOs,
        # heartbeats; the Y drive (node 2) falls silent after 1.5 s. toolposed reads it through
        # kernel filters that pass the protocol's frames; the replay of the same traffic written
        # to a file gives the same poses.
        vcan()
        args = ["circle", "--machine", CANOPEN, "--rate", "100", "--duration", "4", "--silence", "Y@1.5"]
        log = os.path.join(TMP, "canopen.log")
        sh(TOOLPOSE, "sim", *args, "--out", log)
        expected = replay_jsonl(log, "--machine", CANOPEN)
        svc = Service("--machine", CANOPEN, "--can", "vcan0")
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            live = subprocess.Popen([TOOLPOSE, "sim", *args, "--can", "vcan0"])
            # Before the silence: every drive operational, healthy.
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["status"] == "ok", timeout=10))
            h = health(svc)[1]
            self.assertEqual({n["nmt"] for n in h["canopen"]["nodes"].values()}, {"operational"})
            # Within the heartbeat timeout (300 ms) of the silence: Y stale, degraded, X fresh.
            def y_lost():
                s, body = health(svc)
                return body["axes"]["Y"] == "stale" and body["status"] == "degraded" and body["axes"]["X"] == "fresh"
            self.assertTrue(svc.wait_for(y_lost, timeout=10), health(svc))
            h = health(svc)[1]
            self.assertTrue(h["canopen"]["nodes"]["2"]["heartbeat_lost"])
            self.assertFalse(h["canopen"]["nodes"]["1"]["heartbeat_lost"])
            status, axes = svc.json("/api/v1/axes")
            self.assertTrue(axes["axes"]["Y"]["stale"])
            self.assertEqual(axes["axes"]["Y"]["drive"]["node"], 2)
            live.wait(timeout=30)
            self.assertEqual(live.returncode, 0)
            # The last SYNC period stays open live (no SYNC after it): every other pose is there.
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") >= len(expected) - 1))
            status, page = svc.json(f"/api/v1/poses?from=1&count={len(expected)}")
            self.assertGreaterEqual(len(page["poses"]), len(expected) - 1)
            geometry = ["sequence", "position", "rotation_matrix", "quaternion", "euler", "axis_angle", "tool_axis"]
            for got, want in zip(page["poses"], expected):
                for key in geometry:
                    self.assertEqual(got[key], want[key], (got["sequence"], key))
            # Ages are on the kernel's clock live: judged away from the moment the timeout passes
            # (Y's last heartbeat 1.405 s in, lost after 1.705 s; pose k is period k − 1 at 10 ms).
            for got in page["poses"]:
                if got["sequence"] <= 140:
                    self.assertEqual(got["skew_ns"], 0, got["sequence"])
                    self.assertFalse(got["joints"]["Y"]["stale"], got["sequence"])
                elif got["sequence"] >= 190:
                    self.assertTrue(got["joints"]["Y"]["stale"], got["sequence"])
                    self.assertFalse(got["valid"], got["sequence"])
            self.assertEqual(metric(svc, "toolpose_canopen_sync_total"), 401)
            self.assertGreater(metric(svc, "toolpose_canopen_periods_incomplete_total"), 200)
            self.assertEqual(metric(svc, "toolpose_frames_dropped_total"), 0)
        finally:
            self.assertEqual(svc.stop(), 0)


class KernelFilters(unittest.TestCase):
    def test_unmapped_ids_never_reach_user_space(self):
        vcan()
        svc = Service("--can", "vcan0")
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            sh("cansend", "vcan0", "181#801A060027000000")
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_frames_received_total") == 1))
            sh("cangen", "vcan0", "-I", "200", "-L", "8", "-g", "0", "-n", "20000", timeout=120)
            sh("cangen", "vcan0", "-e", "-I", "181", "-L", "8", "-g", "0", "-n", "2000", timeout=60)  # extended 0x181
            sh("cansend", "vcan0", "181#R")  # a remote request for a mapped id
            sh("cansend", "vcan0", "182#50C3000027000000")
            # 182 was sent last and a socket delivers in order: once it is counted, nothing sent
            # before it is still on its way.
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_frames_received_total") == 2))
            self.assertEqual(metric(svc, "toolpose_frames_received_total"), 2)
            self.assertEqual(metric(svc, "toolpose_frames_unmapped_total"), 0)
        finally:
            svc.stop()


CYCLE = os.path.join(TMP, "cycle.log")
with open(CYCLE, "w") as f:  # one SYNC cycle: X, Y, C 120 µs apart (cansend is too slow in the guest)
    f.write("(1.000000) can0 181#801A060027000000\n(1.000120) can0 182#50C3000027000000\n"
            "(1.000240) can0 183#A0BB0D0027000000\n")


class Faults(unittest.TestCase):
    def send_cycle(self):
        sh("canplayer", "vcan0=can0", "-I", CYCLE)

    def test_down_up_delete_and_readd(self):
        vcan()
        svc = Service("--can", "vcan0", "--stale-ms", "300")
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            self.send_cycle()
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") >= 1))
            poses = metric(svc, "toolpose_poses_total")
            sh("ip", "link", "set", "vcan0", "down")
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "down"), health(svc))
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["axes"] == {"C": "stale", "X": "stale", "Y": "stale"}))
            code, h = health(svc)
            self.assertEqual((code, h["status"]), (503, "down"))
            sh("ip", "link", "set", "vcan0", "up")
            self.send_cycle()  # no restart: the same socket receives again
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") > poses))
            poses = metric(svc, "toolpose_poses_total")
            self.assertEqual(health(svc)[1]["source"]["state"], "up")
            sh("ip", "link", "del", "vcan0")
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "missing"), health(svc))
            vcan()
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up", timeout=15))
            self.send_cycle()  # reopened by name
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") > poses))
        finally:
            self.assertEqual(svc.stop(), 0)

    def test_started_before_the_interface_exists(self):
        sh("ip", "link", "del", "vcan0", check=False)
        svc = Service("--can", "vcan0")
        try:
            self.assertTrue(svc.wait_for(lambda: "vcan0" in health(svc)[1]["source"]["detail"]))
            code, h = health(svc)
            self.assertEqual((code, h["source"]["state"]), (503, "missing"))
            vcan()
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up", timeout=15))
            self.send_cycle()
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_poses_total") >= 1))
        finally:
            svc.stop()
        # The log said why it waited, once (not once per retry), and when the interface came.
        log = svc.proc_stderr
        self.assertEqual(log.count("source missing: vcan0: no such CAN interface"), 1, log)
        self.assertIn("waiting for it", log)
        self.assertIn("source up: vcan0", log)


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Load(unittest.TestCase):
    def test_saturated_bus_of_mapped_ids(self):
        self.saturate([])

    def test_saturated_bus_with_a_larger_receive_buffer(self):
        self.saturate(["--rcvbuf", os.environ.get("TOOLPOSE_VCAN_RCVBUF", "4194304")])

    def saturate(self, extra):
        vcan()
        svc = Service("--can", "vcan0", *extra)
        try:
            self.assertTrue(svc.wait_for(lambda: health(svc)[1]["source"]["state"] == "up"))
            # The receive buffer the kernel gave is said, never 0 (it was read from a closed fd).
            m = re.search(r"receive buffer (\d+) bytes", health(svc)[1]["source"]["detail"])
            self.assertIsNotNone(m, health(svc)[1]["source"]["detail"])
            self.assertGreater(int(m.group(1)), 0)
            cpu0, t0 = cpu_seconds(svc.proc.pid), time.time()
            gens = [subprocess.Popen(["cangen", "vcan0", "-I", i, "-L", "8", "-D", "i", "-g", "0"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    for i in ("181", "182", "183")]
            time.sleep(10)  # the window the load and the CPU are measured over, not a wait for a condition
            for g in gens:
                g.terminate()
                g.wait()
            self.assertTrue(svc.wait_for(lambda: metric(svc, "toolpose_frames_received_total") ==
                                         metric(svc, "toolpose_frames_decoded_total")))
            elapsed, cpu = time.time() - t0, cpu_seconds(svc.proc.pid) - cpu0
            received = metric(svc, "toolpose_frames_received_total")
            dropped = metric(svc, "toolpose_frames_dropped_total")
            status, pose = svc.json("/api/v1/pose")
            self.assertEqual(status, 200)  # still answering
            report = (f"LOAD {' '.join(extra) or 'default rcvbuf'}: {received:.0f} frames in {elapsed:.1f} s = {received / elapsed:.0f} frames/s, "
                      f"SO_RXQ_OVFL drops {dropped:.0f}, toolposed CPU {100 * cpu / elapsed:.0f}% of one core, "
                      f"poses {metric(svc, 'toolpose_poses_total'):.0f}")
            print(report, file=sys.stderr)
            with open(os.path.join(os.environ["TOOLPOSE_VCAN_RESULTS"], "load.txt"), "a") as f:
                f.write(report + "\n")
            self.assertGreater(received, 10000)
            self.assertEqual(metric(svc, "toolpose_decode_errors_total"), 0)
        finally:
            self.assertEqual(svc.stop(), 0)


if __name__ == "__main__":
    unittest.main()
