"""A PostgreSQL 15 cluster of the test's own: initdb in a temp dir, the server on a Unix socket in
it and a free port number, stopped and removed at the end. As the `postgres` user when the test
runs as root (the server refuses to run as root)."""
import os
import shutil
import subprocess
import tempfile

BIN = "/usr/lib/postgresql/15/bin"


class Cluster:
    def __init__(self, port=None, tls=None):
        """`tls`: (certificate, key) files: the server also listens on 127.0.0.1 with ssl on."""
        if port is None:
            from harness import free_port  # bench/compare.py passes its own
            port = free_port()
        self.dir = tempfile.mkdtemp(prefix="toolpose-pg-")
        self.data = os.path.join(self.dir, "data")
        self.socket = os.path.join(self.dir, "socket")
        os.makedirs(self.socket)
        self.port = port
        self.as_postgres = os.geteuid() == 0
        if self.as_postgres:
            shutil.chown(self.dir, "postgres")
            shutil.chown(self.socket, "postgres")
        self.run(f"{BIN}/initdb", "-D", self.data, "-A", "trust", "-U", "postgres", "--no-sync")
        self.settings = "-c listen_addresses=''"
        if tls:
            for src, name in zip(tls, ("server.crt", "server.key")):
                dst = os.path.join(self.dir, name)
                shutil.copy(src, dst)
                os.chmod(dst, 0o600)
                if self.as_postgres:
                    shutil.chown(dst, "postgres")
            self.settings = (f"-c listen_addresses=127.0.0.1 -c ssl=on -c ssl_cert_file={self.dir}/server.crt "
                             f"-c ssl_key_file={self.dir}/server.key")
        self.start()

    def run(self, *args):
        cmd = (["runuser", "-u", "postgres", "--"] if self.as_postgres else []) + list(args)
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            raise RuntimeError(" ".join(args) + ": " + r.stdout + r.stderr)
        return r.stdout

    def start(self):
        self.run(f"{BIN}/pg_ctl", "-D", self.data, "-l", os.path.join(self.dir, "server.log"), "-w", "-o",
                 f"-p {self.port} -k {self.socket} {self.settings} -c fsync=off", "start")

    def stop(self, mode="fast"):
        self.run(f"{BIN}/pg_ctl", "-D", self.data, "-m", mode, "-w", "stop")

    @property
    def conninfo(self):
        return f"host={self.socket} port={self.port} dbname=postgres user=postgres"

    def sql(self, query):
        """Rows of `query` as lists of strings (psql's unaligned output)."""
        r = subprocess.run(["psql", "-X", "-q", "-A", "-t", "-F", "\t", "-v", "ON_ERROR_STOP=1", "-d", self.conninfo,
                            "-c", query], capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            raise RuntimeError(f"psql: {query}: {r.stderr}")
        return [line.split("\t") for line in r.stdout.splitlines() if line]

    def close(self):
        try:
            self.stop("immediate")
        except RuntimeError:
            pass
        shutil.rmtree(self.dir, ignore_errors=True)
