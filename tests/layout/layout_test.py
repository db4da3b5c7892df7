"""The layout, checked (CTest layout.rules; docs/architecture.md, "Rooms and links"): every
#include under each source folder against the links the folders may have, and every function's
length against the bound of 80 lines.

Each project header is owned by the folder whose include/ holds it; a file may include the
headers of its own folder and of the folders its row of LINKS names, the libraries its row of
LIBRARIES names, and the standard library. A file that includes anything else fails the test,
named with the line. Functions over MAX_LINES fail it too, except the ones LONG still lists at
most at the length given there (those are being split: a listed function that grows fails, one
split below the bound must leave the list, so the list only shrinks)."""
import glob
import os
import re
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import cxx_scan  # noqa: E402

ROOT = os.environ.get("TOOLPOSE_SOURCE_DIR", os.path.join(HERE, "..", ".."))
MAX_LINES = 80

# The source folders (each one CMake target) and where their headers are.
FOLDERS = {
    "kinematics": "kinematics",
    "can": "can",
    "can_io": "can/io",
    "machine": "machine",
    "service": "service",
    "tools": "tools",
}
# Which folders' headers each may include (docs/architecture.md): kinematics ← machine → can ←
# can_io; service → machine, can, can_io; tools → everything but, in time, the service's HTTP
# and sinks (SERVICE_FOR_TOOLS).
LINKS = {
    "kinematics": set(),
    "can": set(),
    "can_io": {"can"},
    "machine": {"kinematics", "can"},
    "service": {"kinematics", "can", "can_io", "machine"},
    "tools": {"kinematics", "can", "can_io", "machine", "service"},
}
# The headers of the service tools/ may include: the command-line helpers and the historian's
# writer, which `toolpose replay --postgres` uses (no HTTP, no sink).
SERVICE_FOR_TOOLS = {"toolpose/service/cli.hpp", "toolpose/service/historian.hpp"}
# Outside libraries by include prefix, and who may use them. kinematics is Eigen only: no IO,
# JSON or logging; the parsers (can, machine) build without Boost.
LIBRARIES = {
    "Eigen/": {"kinematics", "machine", "service", "tools", "can_io"},
    "nlohmann/": {"machine", "service", "tools"},
    "spdlog/": {"service", "tools", "can_io"},
    "fmt/": {"machine", "service", "tools", "can_io"},  # machine: number formatting only
    "boost/": {"can_io", "service", "tools"},
    "CLI/": {"tools", "service"},
    "zlib.h": {"can", "machine", "service", "tools", "can_io"},
    "urdf_": {"machine"},
    "console_bridge/": {"machine"},  # urdfdom's logger, silenced
    "mosquitto.h": {"service"},
    "openssl/": {"service"},
    "libpq-fe.h": {"service"},
    "protobuf-c/": {"service"},
    "systemd/": {"service"},
    "linux/": {"can", "can_io"},
    "sys/": {"can", "can_io", "machine", "service", "tools"},
    "netinet/": {"can_io", "service"},
    "arpa/": {"can_io", "service"},
    "net/": {"can_io", "service"},
    "poll.h": {"can", "can_io", "service", "tools"},
    "unistd.h": {"can", "can_io", "machine", "service", "tools"},
    "fcntl.h": {"can", "can_io", "machine", "service", "tools"},
    "signal.h": {"service", "tools", "can_io"},
    "dirent.h": {"service", "machine", "tools"},
    "errno.h": {"can", "can_io", "service", "tools", "machine"},
    "ifaddrs.h": {"service"},
    "netdb.h": {"service"},
    "termios.h": {"tools"},
    "iconv.h": {"can"},
}
# Standard headers kinematics may not use: IO and logging stay out of it.
IO_HEADERS = {"iostream", "fstream", "sstream", "cstdio", "ostream", "istream", "iomanip"}
# Functions still over the bound, and the most lines each may have until it is split.
LONG = {
    ("service/src/http_session.hpp", "::on_read"): 147,
    ("service/src/options.cpp", "parse_options"): 125,
    ("machine/src/urdf.cpp", "parse_urdf"): 90,
    ("can/io/src/socketcan_source.cpp", "SocketCanSource::read_batch"): 89,
    ("machine/src/machine_file_tools.cpp", "read_tools"): 87,
    ("tools/main.cpp", "main"): 84,
    ("kinematics/src/tree.cpp", "Model::build"): 84,
    ("service/src/mqtt_client.cpp", "MqttClient::run"): 83,
    ("service/src/routes.cpp", "route_request"): 82,
}
# Headers the build generates (CMake's configure_file, protoc-c), and who includes them.
GENERATED = {"toolpose/version.hpp": {"service", "tools"}, "sparkplug_b.pb-c.h": {"service"}}
STANDARD = re.compile(r"^[a-z_0-9]+(\.h)?$")  # <vector>, <cstdint>, <string.h>: the standard's


def folder_of(path):
    """The folder (FOLDERS key) a source file belongs to: the longest matching prefix."""
    rel = os.path.relpath(path, ROOT).replace(os.sep, "/")
    best = None
    for name, prefix in FOLDERS.items():
        if rel.startswith(prefix + "/") and (best is None or len(prefix) > len(FOLDERS[best])):
            best = name
    return best


def header_owners():
    owners = {}
    for name, prefix in FOLDERS.items():
        inc = os.path.join(ROOT, prefix, "include")
        for p in glob.glob(os.path.join(inc, "**", "*.hpp"), recursive=True):
            owners[os.path.relpath(p, inc).replace(os.sep, "/")] = name
    return owners


def sources():
    for prefix in sorted(set(FOLDERS.values())):
        for p in sorted(glob.glob(os.path.join(ROOT, prefix, "**", "*.[ch]pp"), recursive=True)):
            yield p


def include_problems(path, text, owners):
    """Each include of `text` (the file at `path`) that the rules refuse, as a message."""
    me = folder_of(path)
    rel = os.path.relpath(path, ROOT)
    problems = []
    for n, line in enumerate(text.split("\n"), 1):
        m = re.match(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', line)
        if not m:
            continue
        header = m.group(2)
        if header in GENERATED:
            if me not in GENERATED[header]:
                problems.append(f"{rel}:{n}: {me} may not include {header}")
            continue
        if header in owners:
            owner = owners[header]
            if owner != me and owner not in LINKS[me]:
                problems.append(f"{rel}:{n}: {me} may not include {header} ({owner}'s)")
            elif me == "tools" and owner == "service" and header not in SERVICE_FOR_TOOLS:
                problems.append(f"{rel}:{n}: tools may not include {header} (the service's HTTP or sinks)")
            continue
        if m.group(1) == '"':
            if not os.path.exists(os.path.join(os.path.dirname(path), header)):
                problems.append(f"{rel}:{n}: {header} is no header of this folder or its links")
            continue
        if STANDARD.match(header) and "/" not in header:
            if me == "kinematics" and header in IO_HEADERS:
                problems.append(f"{rel}:{n}: kinematics does no IO (<{header}>)")
            if header in {k for k in LIBRARIES if "/" not in k} and me not in LIBRARIES[header]:
                problems.append(f"{rel}:{n}: {me} may not use <{header}>")
            continue
        lib = next((k for k in LIBRARIES if header.startswith(k)), None)
        if lib is None:
            problems.append(f"{rel}:{n}: <{header}> is no library the layout knows")
        elif me not in LIBRARIES[lib]:
            problems.append(f"{rel}:{n}: {me} may not use <{header}>")
    return problems


def length_problems(path, text):
    rel = os.path.relpath(path, ROOT).replace(os.sep, "/")
    problems = []
    for name, start, lines in cxx_scan.functions(text):
        allowed = LONG.get((rel, name))
        if lines > MAX_LINES and (allowed is None or lines > allowed):
            problems.append(f"{rel}:{start}: {name} is {lines} lines (at most {allowed or MAX_LINES})")
    return problems


class Layout(unittest.TestCase):
    def test_every_include_is_one_the_links_allow(self):
        owners = header_owners()
        self.assertGreater(len(owners), 50)
        problems = []
        for p in sources():
            with open(p, encoding="utf-8") as f:
                problems += include_problems(p, f.read(), owners)
        self.assertEqual(problems, [], "\n".join(problems))

    def test_no_function_is_longer_than_the_bound(self):
        problems, seen = [], set()
        for p in sources():
            with open(p, encoding="utf-8") as f:
                text = f.read()
            problems += length_problems(p, text)
            rel = os.path.relpath(p, ROOT).replace(os.sep, "/")
            seen |= {(rel, n) for n, _, lines in cxx_scan.functions(text) if lines > MAX_LINES}
        self.assertEqual(problems, [], "\n".join(problems))
        # A function split below the bound leaves the list: it only shrinks.
        self.assertEqual(sorted(set(LONG) - seen), [], "split: remove from LONG")

    def test_the_checks_fail_on_what_they_forbid(self):
        # The rules themselves, on files made here: a forbidden include and a long function.
        owners = header_owners()
        kin = os.path.join(ROOT, "kinematics", "src", "made_up.cpp")
        self.assertTrue(include_problems(kin, '#include "toolpose/can/frame.hpp"\n', owners))
        self.assertTrue(include_problems(kin, "#include <iostream>\n", owners))
        self.assertTrue(include_problems(kin, "#include <nlohmann/json.hpp>\n", owners))
        tool = os.path.join(ROOT, "tools", "made_up.cpp")
        self.assertTrue(include_problems(tool, '#include "toolpose/service/server.hpp"\n', owners))
        self.assertEqual(include_problems(tool, '#include "toolpose/service/cli.hpp"\n', owners), [])
        mach = os.path.join(ROOT, "machine", "src", "made_up.cpp")
        self.assertTrue(include_problems(mach, "#include <boost/asio.hpp>\n", owners))
        self.assertEqual(include_problems(mach, '#include "toolpose/kinematics/tree.hpp"\n', owners), [])
        body = "int f(int x) {\n" + "  x += 1;\n" * MAX_LINES + "  return x;\n}\n"
        self.assertTrue(length_problems(kin, body))
        self.assertEqual(length_problems(kin, "int f(int x) {\n  return x;\n}\n"), [])


if __name__ == "__main__":
    unittest.main()
