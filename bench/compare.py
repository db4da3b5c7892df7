#!/usr/bin/python3
"""Runs every comparison of docs/performance.md and prints one table and a RESULT line. Called by bench/run
after the Release build; see docs/performance.md.

Each figure is the median of several runs, with min and max. Targets are reported as met or
missed; the exit code is 0 either way (timings on shared machines are noisy) unless a comparison
could not run at all."""
import argparse
import json
import os
import platform
import re
import shutil
import signal
import socket
import ssl
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPLAY_LINES = 1_000_000


class Table:
    def __init__(self):
        self.rows = []  # (section, name, unit, samples, note)
        self.ratios = {}
        self.targets = []  # (text, value, met)

    def add(self, section, name, unit, samples, note=""):
        self.rows.append((section, name, unit, list(samples), note))
        return statistics.median(samples)

    def target(self, key, text, value, met):
        self.ratios[key] = value
        self.targets.append((text, value, met))

    @staticmethod
    def fmt(v):
        if v >= 1e6:
            return f"{v / 1e6:.2f} M"
        if v >= 1e4:
            return f"{v / 1e3:.1f} k"
        if v >= 100:
            return f"{v:.0f}"
        if v >= 10:
            return f"{v:.1f}"
        return f"{v:.2f}"

    def lines(self, markdown=False):
        out = []
        if markdown:
            out.append("| Measure | Median | Min | Max | Unit | Runs | Note |")
            out.append("|---|---:|---:|---:|---|---:|---|")
        else:
            out.append(f"{'Measure':<48} {'median':>10} {'min':>10} {'max':>10}  {'unit':<10} runs  note")
        section = None
        for sec, name, unit, samples, note in self.rows:
            med, lo, hi = statistics.median(samples), min(samples), max(samples)
            if markdown:
                if sec != section:
                    out.append(f"| **{sec}** | | | | | | |")
                out.append(f"| {name} | {self.fmt(med)} | {self.fmt(lo)} | {self.fmt(hi)} | {unit} | {len(samples)} | {note} |")
            else:
                if sec != section:
                    out.append(f"-- {sec}")
                out.append(f"  {name:<46} {self.fmt(med):>10} {self.fmt(lo):>10} {self.fmt(hi):>10}  {unit:<10} {len(samples):>4}  {note}")
            section = sec
        out.append("")
        if markdown:
            out.append("| Target | Measured | |")
            out.append("|---|---:|---|")
        for text, value, met in self.targets:
            verdict = "met" if met else "MISSED"
            if markdown:
                out.append(f"| {text} | {value:.3g} | {verdict} |")
            else:
                out.append(f"target {text:<52} {value:>10.3g}  {verdict}")
        return out


def log(msg):
    print(f"bench: {msg}", file=sys.stderr, flush=True)


def timed(cmd, runs, stdout=subprocess.DEVNULL, stdin=None):
    """Wall-clock seconds of `runs` runs of cmd (each must exit 0)."""
    samples = []
    for _ in range(runs):
        fin = open(stdin, "rb") if stdin else None
        t0 = time.perf_counter()
        r = subprocess.run(cmd, stdout=stdout, stderr=subprocess.PIPE, stdin=fin)
        dt = time.perf_counter() - t0
        if fin:
            fin.close()
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr.decode()[-500:]}")
        samples.append(dt)
    return samples


# ---- 1. forward kinematics ----

def google_benchmark(binary, runs, extra=()):
    """Per-repetition real times (ns) and counters of a Google Benchmark binary."""
    r = subprocess.run([binary, f"--benchmark_repetitions={runs}", "--benchmark_min_time=0.2",
                        "--benchmark_format=json", *extra], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{binary} failed: {r.stderr[-2000:]}")
    for line in r.stderr.splitlines():
        if line.startswith("bench_fk:"):
            log(line)
    data = json.loads(r.stdout)
    out = {}
    for b in data["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        scale = {"ns": 1, "us": 1e3, "ms": 1e6}[b["time_unit"]]
        out.setdefault(b["run_name"], []).append(dict(b, real_ns=b["real_time"] * scale))
    return out


def forward_kinematics(t, build, runs):
    log("forward kinematics: toolpose vs Orocos KDL")
    res = google_benchmark(os.path.join(build, "bench", "bench_fk"), runs)
    ns = {name: [r["real_ns"] for r in reps] for name, reps in res.items()}
    sec = "Forward kinematics (ns per pose)"
    tp = t.add(sec, "mill-turn spindle→tool: toolpose RelativePath", "ns", ns["BM_MillTurn_Toolpose"],
               "what PoseSolver runs")
    tree = t.add(sec, "mill-turn: toolpose whole tree + relative_pose", "ns", ns["BM_MillTurn_ToolposeTree"])
    kdl_tree = t.add(sec, "mill-turn: KDL TreeFkSolverPos ×2 + Inverse", "ns", ns["BM_MillTurn_KdlTree"])
    kdl_chain = t.add(sec, "mill-turn: KDL ChainFkSolverPos (getChain)", "ns", ns["BM_MillTurn_KdlChain"])
    full = t.add(sec, "mill-turn: toolpose full pose (quat, Euler, axis-angle)", "ns",
                 ns["BM_MillTurn_ToolposeFullPose"])
    full_v = t.add(sec, "mill-turn: toolpose full pose with velocity (J·q̇)", "ns",
                   ns["BM_MillTurn_ToolposeFullPoseWithVelocity"], "what the data path runs")
    t.add(sec, "mill-turn spindle→tool: toolpose RelativePath with velocity", "ns",
          ns["BM_MillTurn_ToolposeVelocity"])
    t.ratios["velocity_cost_ns"] = full_v - full
    arm = t.add(sec, "6R DH arm: toolpose RelativePath", "ns", ns["BM_Arm6R_Toolpose"])
    kdl_arm = t.add(sec, "6R DH arm: KDL ChainFkSolverPos (Frame::DH)", "ns", ns["BM_Arm6R_KdlChain"])
    jac = t.add(sec, "6R DH arm: toolpose Jacobian (6×6, analytic along the path)", "ns",
                ns["BM_Arm6R_ToolposeJacobian"])
    kdl_jac = t.add(sec, "6R DH arm: KDL ChainJntToJacSolver", "ns", ns["BM_Arm6R_KdlJacobian"])
    t.ratios["jacobian_vs_kdl"] = kdl_jac / jac
    t.target("fk_vs_kdl_tree", "FK: KDL tree solver / toolpose >= 10", kdl_tree / tp, kdl_tree / tp >= 10)
    t.ratios["fk_vs_kdl_chain"] = kdl_chain / tp
    t.ratios["fk_tree_vs_kdl_tree"] = kdl_tree / tree
    t.ratios["dh6r_vs_kdl_chain"] = kdl_arm / arm


def frame_path(t, build, runs):
    log("frame → pose path micro-benchmarks")
    res = google_benchmark(os.path.join(build, "bench", "bench_path"), runs)
    sec = "Frame → pose path (in memory, one core)"
    t.add(sec, "candump parse", "lines/s", [r["items_per_second"] for r in res["BM_CandumpParse"]])
    t.add(sec, "decode + form poses + kinematics", "frames/s", [r["items_per_second"] for r in res["BM_PosePipeline"]])
    t.add(sec, "pose JSON into a buffer", "ns", [r["real_ns"] for r in res["BM_LivePoseJson"]])


# ---- 2. replay throughput ----

def make_recording(build, path):
    if os.path.exists(path):
        with open(path, "rb") as f:
            if sum(1 for _ in f) == REPLAY_LINES:
                return
    log(f"making {path}: {REPLAY_LINES} lines of `toolpose sim circle`")
    # 3 frames per 1 ms cycle: 333.4 s of the program, cut to exactly REPLAY_LINES lines.
    tmp = path + ".tmp"
    subprocess.run([os.path.join(build, "tools", "toolpose"), "sim", "circle", "--duration", "333.4",
                    "--out", tmp], check=True)
    with open(tmp, "rb") as src, open(path, "wb") as dst:
        for i, line in enumerate(src):
            if i == REPLAY_LINES:
                break
            dst.write(line)
    os.remove(tmp)


def replay(t, build, runs, recording):
    toolpose = os.path.join(build, "tools", "toolpose")
    sec = f"Replay throughput ({REPLAY_LINES:,} lines, {os.path.getsize(recording) / 1e6:.0f} MB, page cache warm)"
    log("replay: wc -l, toolpose replay, log2long, python-can")
    wc = timed(["wc", "-l", recording], runs)  # also warms the page cache
    summary = timed([toolpose, "replay", "--format", "summary", "--no-progress", recording], runs)
    csv = timed([toolpose, "replay", "--format", "csv", "--no-progress", recording], runs)
    jsonl = timed([toolpose, "replay", "--format", "jsonl", "--no-progress", recording], runs)
    log2long = timed(["log2long"], runs, stdin=recording)
    python = []
    for _ in range(max(3, runs // 2)):
        out = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "bench", "python_can_reader.py"), recording],
                             capture_output=True, text=True, check=True).stdout
        frames = int(out.split()[0])
        if frames != REPLAY_LINES:
            raise RuntimeError(f"python-can read {frames} frames, expected {REPLAY_LINES}")
        python.append(float(re.search(r"seconds=([\d.]+)", out).group(1)))
    rate = lambda s: [REPLAY_LINES / x for x in s]
    wc_rate = t.add(sec, "wc -l (reading the bytes: the floor)", "lines/s", rate(wc))
    tp_rate = t.add(sec, "toolpose replay --format summary", "lines/s", rate(summary),
                    "whole process; last pose computed")
    t.add(sec, "toolpose replay --format csv > /dev/null", "lines/s", rate(csv), "every pose computed")
    t.add(sec, "toolpose replay --format jsonl > /dev/null", "lines/s", rate(jsonl), "every pose computed")
    l2l_rate = t.add(sec, "can-utils log2long > /dev/null", "lines/s", rate(log2long))
    py_rate = t.add(sec, "python-can CanutilsLogReader + unpack X, Y, C", "lines/s", rate(python),
                    "its loop alone (no start-up)")
    t.target("replay_vs_python_can", "replay: toolpose / python-can >= 50", tp_rate / py_rate, tp_rate / py_rate >= 50)
    t.target("replay_slowdown_vs_wc", "replay: wc -l / toolpose <= 3", wc_rate / tp_rate,
             wc_rate / tp_rate <= 3)
    t.ratios["replay_vs_log2long"] = tp_rate / l2l_rate
    jsonl_rate = statistics.median(rate(jsonl))
    t.target("jsonl_over_summary", "replay: jsonl time / summary time <= 2 (the pose JSON's cost)",
             tp_rate / jsonl_rate, tp_rate / jsonl_rate <= 2)
    t.ratios["jsonl_lines_per_s"] = statistics.median(rate(jsonl))


def cpu_seconds(pid):
    """User + system CPU of a process so far (/proc/PID/stat, clock ticks)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def idle_replay(t, build, runs, seconds=10):
    """toolposed replaying 8000 frames/s at real time with no client: its CPU (cores)."""
    recording = os.path.join(build, "bench-data", "replay-8000fps.log")
    if not os.path.exists(recording):
        subprocess.run([os.path.join(build, "tools", "toolpose"), "sim", "circle", "--rate", "2667", "--duration",
                        "60", "--out", recording], check=True)
    log(f"idle replay: toolposed --replay at 8000 frames/s, no client, {seconds} s a run")
    cores = []
    for _ in range(runs):
        port = free_port()
        d = toolposed(build, recording, port, loop=True)
        try:
            time.sleep(1)
            c0, t0 = cpu_seconds(d.proc.pid), time.perf_counter()
            time.sleep(seconds)
            cores.append((cpu_seconds(d.proc.pid) - c0) / (time.perf_counter() - t0))
        finally:
            d.stop()
    sec = "Idle replay (toolposed --replay --rate 1, 8000 frames/s, no client)"
    value = t.add(sec, "toolposed CPU", "cores", cores, "user + system, /proc")
    t.target("idle_replay_cores", "idle replay: CPU <= 0.05 cores", value, value <= 0.05)


def count_events(port, clients, seconds, pid):
    """`clients` event streams read for `seconds`: events delivered, and toolposed's CPU meanwhile."""
    import selectors
    sel = selectors.DefaultSelector()
    socks = []
    for _ in range(clients):
        s = socket.create_connection(("127.0.0.1", port))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        s.sendall(b"GET /api/v1/stream?max_rate_hz=0 HTTP/1.1\r\nHost: bench\r\n\r\n")
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ, [b"", 0])
        socks.append(s)
    marker = b"event: pose"

    def read(deadline, counting):
        events = 0
        while time.perf_counter() < deadline:
            for key, _ in sel.select(0.05):
                try:
                    chunk = key.fileobj.recv(1 << 20)
                except BlockingIOError:
                    continue
                if not chunk:
                    raise RuntimeError("toolposed closed an event stream")
                state = key.data
                data = state[0] + chunk
                n = data.count(marker)
                state[0] = data[-(len(marker) - 1):]
                if counting:
                    events += n
        return events

    read(time.perf_counter() + 1, False)  # every stream under way
    c0, t0 = cpu_seconds(pid), time.perf_counter()
    events = read(t0 + seconds, True)
    elapsed = time.perf_counter() - t0
    cpu = cpu_seconds(pid) - c0
    for s in socks:
        s.close()
    return events / elapsed, cpu / elapsed, cpu / max(events, 1)


def fanout(t, build, runs, recording, seconds=5):
    """Event-stream fan-out: 1, 10 and 100 clients of every pose, 2000 poses a second."""
    sec = "Event-stream fan-out (toolposed --replay --rate 2: 2000 poses/s, every pose to every client)"
    log("fan-out: 1, 10, 100 event-stream clients")
    for clients in (1, 10, 100):
        per_event, delivered = [], []
        for _ in range(runs):
            port = free_port()
            cmd = [os.path.join(build, "service", "toolposed"), "--replay", recording, "--rate", "2", "--loop",
                   "--listen", f"127.0.0.1:{port}", "--log-level", "warn", "--max-connections", "400"]
            d = Daemon(cmd, f"http://127.0.0.1:{port}/healthz")
            try:
                rate, _, cpu_per_event = count_events(port, clients, seconds, d.proc.pid)
            finally:
                d.stop()
            per_event.append(cpu_per_event * 1e6)
            delivered.append(rate)
        t.add(sec, f"{clients} clients: events delivered", "events/s", delivered)
        value = t.add(sec, f"{clients} clients: toolposed CPU per event", "us", per_event)
        if clients == 100:
            t.target("sse_cpu_us_per_event_100", "fan-out: CPU per event, 100 clients <= 1 us", value, value <= 1)


def postgres(t, build, runs, recording):
    """replay --postgres into a PostgreSQL 15 cluster of its own (tests/service/pg.py's: a temp
    dir, a Unix socket, fsync off), a new run each time, into the same growing table."""
    sys.path.insert(0, os.path.join(ROOT, "tests", "service"))
    from pg import Cluster
    log("postgres: replay --postgres into a cluster in a temp dir")
    pg = Cluster(port=free_port())
    try:
        toolpose = os.path.join(build, "tools", "toolpose")
        seconds, poses = [], 0
        for _ in range(runs):
            t0 = time.perf_counter()
            r = subprocess.run([toolpose, "replay", recording, "--postgres", pg.conninfo], capture_output=True,
                               text=True, check=True)
            seconds.append(time.perf_counter() - t0)
            poses = int(re.search(r"(\d+) poses stored as run", r.stderr).group(1))
        sec = f"PostgreSQL ({poses:,} poses a run, local PostgreSQL 15, Unix socket, fsync off)"
        rate = t.add(sec, "toolpose replay --postgres (binary COPY)", "poses/s", [poses / s for s in seconds],
                     "whole process, commit included")
        t.target("postgres_replay_poses_per_s", "replay --postgres >= 200000 poses/s", rate, rate >= 200_000)
    finally:
        pg.close()


# ---- 3. HTTP and 4. latency ----

def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url, timeout=15):
    deadline = time.time() + timeout
    # The bench's own certificate (https): made a moment ago, checked by nobody but wrk.
    unchecked = ssl._create_unverified_context() if url.startswith("https") else None
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2, context=unchecked) as r:
                return r.read()
        except Exception:
            if time.time() > deadline:
                raise
            time.sleep(0.1)


class Daemon:
    def __init__(self, cmd, url):
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            wait_http(url)
        except Exception:
            self.stop()
            raise RuntimeError(f"{cmd[0]} did not come up: {self.proc.stderr.read().decode()[-1000:]}")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def toolposed(build, recording, port, loop, tls=None):
    """`tls`: (cert, key) to serve HTTPS."""
    cmd = [os.path.join(build, "service", "toolposed"), "--replay", recording, "--rate", "1",
           "--listen", f"127.0.0.1:{port}", "--log-level", "warn"]
    if loop:
        cmd.append("--loop")
    if tls:
        cmd += ["--tls-cert", tls[0], "--tls-key", tls[1]]
    return Daemon(cmd, f"{'https' if tls else 'http'}://127.0.0.1:{port}/healthz")


def certificate(tmp):
    """A self-signed P-256 certificate for 127.0.0.1 (the same pair for toolposed and nginx)."""
    cert, key = os.path.join(tmp, "bench.pem"), os.path.join(tmp, "bench.key")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                    "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", key, "-out", cert], check=True, capture_output=True)
    os.chmod(key, 0o644)  # nginx reads it as root, but its workers may run as nobody
    return cert, key


def nginx(tmp, body, workers, tls=None):
    port = free_port()
    www = os.path.join(tmp, "www")
    os.makedirs(www, exist_ok=True)
    with open(os.path.join(www, "pose.json"), "wb") as f:
        f.write(body)
    for p in (tmp, www, os.path.join(www, "pose.json")):
        os.chmod(p, 0o755)  # nginx's workers may run as nobody
    conf = os.path.join(tmp, f"nginx-{workers}{'-tls' if tls else ''}.conf")
    # TLS as toolposed does it: 1.2 and 1.3, Mozilla's intermediate ciphers, a session cache.
    ssl_conf = f"""ssl_certificate {tls[0]}; ssl_certificate_key {tls[1]};
    ssl_protocols TLSv1.2 TLSv1.3; ssl_session_cache shared:bench:1m; ssl_session_tickets on;
    ssl_ciphers ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305:DHE-RSA-AES128-GCM-SHA256:DHE-RSA-AES256-GCM-SHA384:DHE-RSA-CHACHA20-POLY1305;""" if tls else ""
    with open(conf, "w") as f:
        f.write(f"""worker_processes {workers};
pid {tmp}/nginx-{workers}.pid;
error_log {tmp}/nginx-error.log;
events {{ worker_connections 1024; }}
http {{
  access_log off;
  client_body_temp_path {tmp}/body; proxy_temp_path {tmp}/proxy; fastcgi_temp_path {tmp}/fcgi;
  uwsgi_temp_path {tmp}/uwsgi; scgi_temp_path {tmp}/scgi;
  server {{
    listen 127.0.0.1:{port}{' ssl' if tls else ''};
    {ssl_conf}
    root {www};
    location / {{ default_type application/json; }}
  }}
}}
""")
    binary = shutil.which("nginx") or "/usr/sbin/nginx"  # /usr/sbin is not on every user's PATH
    url = f"{'https' if tls else 'http'}://127.0.0.1:{port}/pose.json"
    d = Daemon([binary, "-p", tmp, "-c", conf, "-g", "daemon off;"], url)
    return d, url


def wrk(url, runs):
    """req/s, p50 ms, p99 ms per run of wrk -t2 -c64 -d10s."""
    out = []
    for _ in range(runs):
        r = subprocess.run(["wrk", "-t2", "-c64", "-d10s", "--latency", url], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"wrk failed: {r.stderr}")
        text = r.stdout
        if "Non-2xx" in text:
            raise RuntimeError(f"wrk saw error responses from {url}:\n{text}")
        rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
        lat = {}
        for pct, val, unit in re.findall(r"^\s+(50|99)%\s+([\d.]+)(us|ms|s)\s*$", text, re.M):
            lat[pct] = float(val) * {"us": 1e-3, "ms": 1, "s": 1e3}[unit]
        errors = re.search(r"Socket errors: (.*)", text)
        if errors:
            log(f"wrk socket errors on {url}: {errors.group(1)}")
        out.append((rps, lat["50"], lat["99"]))
    return out


def metrics(port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
        return r.read().decode()


def latency_quantiles(text):
    """p50, p99 (interpolated within buckets, as Prometheus' histogram_quantile) and max, in µs."""
    buckets = []
    for le, n in re.findall(r'^toolpose_pose_latency_seconds_bucket\{le="([^"]+)"\} (\d+)$', text, re.M):
        buckets.append((float("inf") if le == "+Inf" else float(le), int(n)))
    total = buckets[-1][1]
    mx = float(re.search(r"^toolpose_pose_latency_max_seconds (\S+)$", text, re.M).group(1))

    def q(frac):
        rank = frac * total
        lo_bound, lo_count = 0.0, 0
        for bound, count in buckets:
            if count >= rank:
                if bound == float("inf"):
                    return mx * 1e6
                width = count - lo_count
                return (lo_bound + (bound - lo_bound) * ((rank - lo_count) / width if width else 1)) * 1e6
            lo_bound, lo_count = bound, count
        return mx * 1e6

    return q(0.5), q(0.99), mx * 1e6, total


def http_and_latency(t, build, runs, recording, latency_seconds):
    http_runs = max(3, runs // 2)
    tmp = tempfile.mkdtemp(prefix="toolpose-bench-")
    try:
        # 4. latency first, on an otherwise idle machine.
        log(f"latency: toolposed replaying at real time for {latency_seconds} s")
        port = free_port()
        d = toolposed(build, recording, port, loop=False)
        samples = []
        try:
            for _ in range(runs):
                time.sleep(latency_seconds / runs)
                samples.append(latency_quantiles(metrics(port)))
        finally:
            d.stop()
        p50, p99, mx, n = samples[-1]
        sec = "Pipeline latency, frame receipt → pose published (real-time replay)"
        t.add(sec, "p50 (histogram, interpolated)", "µs", [s[0] for s in samples], f"{n} poses at the end")
        t.add(sec, "p99 (histogram, interpolated)", "µs", [s[1] for s in samples])
        t.add(sec, "max", "µs", [s[2] for s in samples])
        p99_med = statistics.median(s[1] for s in samples)
        t.target("latency_p99_us", "latency: p99 <= 1000 µs", p99_med, p99_med <= 1000)

        # 3. HTTP.
        log("http: wrk on toolposed GET /api/v1/pose (replay looping) and on nginx")
        port = free_port()
        d = toolposed(build, recording, port, loop=True)
        try:
            time.sleep(1)
            body = wait_http(f"http://127.0.0.1:{port}/api/v1/pose")
            tp = wrk(f"http://127.0.0.1:{port}/api/v1/pose", http_runs)
            under_load = latency_quantiles(metrics(port))
        finally:
            d.stop()
        results = {}
        for workers in ("1", "auto"):
            ng, url = nginx(tmp, body, workers)
            try:
                results[workers] = wrk(url, http_runs)
            finally:
                ng.stop()
        sec = f"HTTP, wrk -t2 -c64 -d10s on loopback, {len(body)}-byte body"
        tp_rps = t.add(sec, "toolposed GET /api/v1/pose: req/s", "req/s", [r[0] for r in tp], "1 HTTP thread")
        t.add(sec, "toolposed: p50 latency", "ms", [r[1] for r in tp])
        t.add(sec, "toolposed: p99 latency", "ms", [r[2] for r in tp])
        ng1 = t.add(sec, "nginx static file, worker_processes 1: req/s", "req/s", [r[0] for r in results["1"]])
        t.add(sec, "nginx, worker_processes 1: p50 latency", "ms", [r[1] for r in results["1"]])
        t.add(sec, "nginx, worker_processes 1: p99 latency", "ms", [r[2] for r in results["1"]])
        nga = t.add(sec, "nginx static file, worker_processes auto: req/s", "req/s", [r[0] for r in results["auto"]],
                    f"{os.cpu_count()} workers")
        t.add(sec, "nginx, worker_processes auto: p99 latency", "ms", [r[2] for r in results["auto"]])
        t.add(sec, "toolposed pose latency p99 during the wrk runs", "µs", [under_load[1]])
        best = max(ng1, nga)
        t.target("http_vs_nginx", "HTTP: toolposed / best nginx req/s >= 0.5", tp_rps / best, tp_rps / best >= 0.5)
        t.ratios["http_vs_nginx_1worker"] = tp_rps / ng1

        # 3b. HTTPS: the same bytes over TLS with the same certificate, nginx with one worker.
        log("https: wrk on toolposed --tls-cert GET /api/v1/pose and on nginx ssl, one worker")
        tls = certificate(tmp)
        port = free_port()
        d = toolposed(build, recording, port, loop=True, tls=tls)
        try:
            time.sleep(1)
            tps = wrk(f"https://127.0.0.1:{port}/api/v1/pose", http_runs)
        finally:
            d.stop()
        ng, url = nginx(tmp, body, "1", tls=tls)
        try:
            ngs = wrk(url, http_runs)
        finally:
            ng.stop()
        sec = f"HTTPS (TLS 1.3, same P-256 certificate), wrk -t2 -c64 -d10s, {len(body)}-byte body"
        tps_rps = t.add(sec, "toolposed --tls-cert GET /api/v1/pose: req/s", "req/s", [r[0] for r in tps])
        t.add(sec, "toolposed: p99 latency", "ms", [r[2] for r in tps])
        ngs_rps = t.add(sec, "nginx ssl static file, worker_processes 1: req/s", "req/s", [r[0] for r in ngs])
        t.add(sec, "nginx ssl: p99 latency", "ms", [r[2] for r in ngs])
        t.target("https_vs_nginx_1worker", "HTTPS: toolposed / nginx (1 worker) req/s >= 1.0", tps_rps / ngs_rps,
                 tps_rps / ngs_rps >= 1.0)
        t.ratios["https_over_http"] = tps_rps / tp_rps
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ---- 5. MQTT ----

def mosquitto(tmp):
    port = free_port()
    conf = os.path.join(tmp, "mosquitto.conf")
    with open(conf, "w") as f:
        f.write(f"listener {port} 127.0.0.1\npersistence false\nallow_anonymous true\n"
                "max_queued_messages 1000000\n")
    proc = subprocess.Popen(["mosquitto", "-c", conf], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return proc, port
        except OSError:
            time.sleep(0.05)
    proc.kill()
    raise RuntimeError("mosquitto did not start")


class BrokerSink:
    """A sink on a broker for the bench: how to ask toolposed for every pose, what to subscribe to,
    which counter says how many it published."""

    def __init__(self, name, args, topic, published_metric, target, minimum):
        self.name, self.args, self.topic = name, args, topic
        self.published_metric, self.target, self.minimum = published_metric, target, minimum


MQTT_SINK = BrokerSink("MQTT", lambda url: ["--mqtt", url, "--mqtt-rate-hz", "0"], "toolpose/+/pose",
                       r'^toolpose_mqtt_messages_published_total\{topic="pose"\} (\S+)$', "mqtt_poses_per_s", 20000)
SPARKPLUG_SINK = BrokerSink(
    "Sparkplug B", lambda url: ["--sparkplug", url, "--sparkplug-group", "Bench", "--sparkplug-rate-hz", "0"],
    "spBv1.0/Bench/DDATA/#", r'^toolpose_sparkplug_messages_total\{type="DDATA"\} (\S+)$',
    "sparkplug_ddata_per_s", 20000)


def broker_sink(t, build, runs, recording, latency_seconds, sink):
    tmp = tempfile.mkdtemp(prefix="toolpose-bench-broker-")
    broker, broker_port = mosquitto(tmp)
    url = f"mqtt://127.0.0.1:{broker_port}"
    try:
        # Delivered: a replay at full speed, every pose published; a local subscriber stamps each.
        rates = []
        published = []
        for run in range(runs):
            stamps = os.path.join(tmp, f"stamps-{run}.txt")
            with open(stamps, "w") as out:
                sub = subprocess.Popen(["stdbuf", "-oL", "mosquitto_sub", "-p", str(broker_port),
                                        "-t", sink.topic, "-F", "%U"], stdout=out)
            time.sleep(0.3)
            port = free_port()
            d = Daemon([os.path.join(build, "service", "toolposed"), "--replay", recording, "--rate", "0",
                        "--listen", f"127.0.0.1:{port}", "--log-level", "warn", "--history", "1000000",
                        *sink.args(url)], f"http://127.0.0.1:{port}/healthz")
            try:
                deadline = time.time() + 120
                while time.time() < deadline:
                    if 'state":"finished' in urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz").read().decode():
                        break
                    time.sleep(0.2)
                time.sleep(2)  # the sink catches up
                m = metrics(port)
                pub = float(re.search(sink.published_metric, m, re.M).group(1))
            finally:
                d.stop()
            time.sleep(1)
            sub.terminate()
            sub.wait()
            with open(stamps) as f:
                times = [float(x) for x in f.read().split()]
            if len(times) > 2:
                rates.append((len(times) - 1) / (times[-1] - times[0]))
            published.append(pub)
        sec = f"{sink.name}: every pose of a full-speed replay to a local mosquitto_sub"
        delivered = t.add(sec, "messages delivered to the subscriber", "msg/s", rates,
                          f"{statistics.median(published):.0f} published per run")
        t.target(sink.target, f"{sink.name}: >= {sink.minimum} messages/s delivered", delivered,
                 delivered >= sink.minimum)

        # Latency with and without the sink (every pose published), replay at real time.
        def p99(extra):
            port = free_port()
            d = Daemon([os.path.join(build, "service", "toolposed"), "--replay", recording, "--rate", "1",
                        "--listen", f"127.0.0.1:{port}", "--log-level", "warn", *extra],
                       f"http://127.0.0.1:{port}/healthz")
            try:
                time.sleep(latency_seconds)
                return latency_quantiles(metrics(port))[1]
            finally:
                d.stop()
        without = [p99([]) for _ in range(max(1, runs // 2))]
        with_sink = [p99(sink.args(url)) for _ in range(max(1, runs // 2))]
        sec = f"Pipeline latency p99 with and without the {sink.name} sink (real-time replay)"
        a = t.add(sec, "without the sink", "µs", without)
        b = t.add(sec, "with the sink, every pose", "µs", with_sink)
        key = sink.target.replace("_per_s", "").rsplit("_", 1)[0]
        t.target(f"{key}_latency_ratio", f"{sink.name}: latency p99 with / without <= 1.25 (noise)", b / a,
                 b / a <= 1.25)
    finally:
        broker.terminate()
        broker.wait()
        shutil.rmtree(tmp, ignore_errors=True)


def machine_description():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            m = re.search(r"model name\s*:\s*(.*)", f.read())
            cpu = m.group(1) if m else cpu
    except OSError:
        pass
    cxx = subprocess.run(["c++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return f"{cpu}, {os.cpu_count()} cores, Linux {platform.release()}, {cxx}"


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--build", required=True, help="Release build directory with the bench targets")
    ap.add_argument("--runs", type=int, default=5, help="runs per figure (median, min, max)")
    ap.add_argument("--latency-seconds", type=float, default=10)
    ap.add_argument("--markdown", help="also write the table as Markdown to this file")
    ap.add_argument("--only", nargs="*", default=["fk", "path", "replay", "idle", "fanout", "postgres",
                                                          "http", "mqtt", "sparkplug"])
    args = ap.parse_args()

    t = Table()
    recording = os.path.join(args.build, "bench-data", "replay-1M.log")
    os.makedirs(os.path.dirname(recording), exist_ok=True)
    if "fk" in args.only:
        forward_kinematics(t, args.build, args.runs)
    if "path" in args.only:
        frame_path(t, args.build, args.runs)
    if {"replay", "fanout", "postgres", "http", "mqtt", "sparkplug"} & set(args.only):
        make_recording(args.build, recording)
    if "replay" in args.only:
        replay(t, args.build, args.runs, recording)
    if "idle" in args.only:
        idle_replay(t, args.build, args.runs)
    if "fanout" in args.only:
        fanout(t, args.build, args.runs, recording)
    if "postgres" in args.only:
        postgres(t, args.build, args.runs, recording)
    if "http" in args.only:
        http_and_latency(t, args.build, args.runs, recording, args.latency_seconds)
    if "mqtt" in args.only:
        broker_sink(t, args.build, args.runs, recording, args.latency_seconds, MQTT_SINK)
    if "sparkplug" in args.only:
        broker_sink(t, args.build, args.runs, recording, args.latency_seconds, SPARKPLUG_SINK)

    machine = machine_description()
    print(f"toolpose benchmarks — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} — {machine}")
    print("\n".join(t.lines()))
    met = sum(1 for _, _, ok in t.targets if ok)
    fields = " ".join(f"{k}={v:.4g}" for k, v in t.ratios.items())
    print(f"RESULT {fields} targets_met={met}/{len(t.targets)}")
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {machine}.\n\n")
            f.write("\n".join(t.lines(markdown=True)) + "\n\n")
            f.write(f"```\nRESULT {fields} targets_met={met}/{len(t.targets)}\n```\n")


if __name__ == "__main__":
    main()
