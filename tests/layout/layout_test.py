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
    "service_core": "service/core",
    "service_http": "service/http",
    "historian": "service/historian",
    "service_mqtt": "service/mqtt",
    "service_shdr": "service/shdr",
    "service_sparkplug": "service/sparkplug",
    "service_postgres": "service/historian/sink",
    "service": "service",  # the wiring: the command line, run_service, main
    "tools": "tools",
}
# The sinks' rooms (toolpose_sink in service/CMakeLists.txt's list).
SINKS = {"service_mqtt", "service_shdr", "service_sparkplug", "service_postgres"}
BASE = {"kinematics", "can", "can_io", "machine"}
# Which folders' headers each may include (docs/architecture.md, "Rooms and links"):
# kinematics ← machine → can ← can_io; the service's core → those; HTTP → the core; each sink →
# the core (Sparkplug B → MQTT's broker connection too; the PostgreSQL sink → the historian's
# writer); the wiring → every room. HTTP links no sink, no sink HTTP, the core neither. tools →
# everything but the service's HTTP, its sinks and its wiring.
LINKS = {
    "kinematics": set(),
    "can": set(),
    "can_io": {"can"},
    "machine": {"kinematics", "can"},
    "historian": {"kinematics", "can", "machine"},
    "service_core": BASE,
    "service_http": BASE | {"service_core"},
    "service_mqtt": BASE | {"service_core"},
    "service_shdr": BASE | {"service_core"},
    "service_sparkplug": BASE | {"service_core", "service_mqtt"},
    "service_postgres": BASE | {"service_core", "historian"},
    "service": BASE | {"service_core", "service_http", "historian"} | SINKS,
    "tools": BASE | {"service_core", "historian"},
}
# Outside libraries by include prefix, and who may use them. kinematics is Eigen only: no IO,
# JSON or logging; the parsers (can, machine) build without Boost.
SERVICE = {"service", "service_core", "service_http"} | SINKS  # the service's rooms
LIBRARIES = {
    "Eigen/": {"kinematics", "machine", "tools", "can_io"} | SERVICE,
    "nlohmann/": {"machine", "tools", "historian"} | SERVICE,
    "spdlog/": {"tools", "can_io"} | SERVICE,
    "fmt/": {"machine", "tools", "can_io"} | SERVICE,  # machine: number formatting only
    "boost/": {"can_io", "tools"} | SERVICE,
    "CLI/": {"tools"} | SERVICE,
    "zlib.h": {"can", "machine", "tools", "can_io", "historian"} | SERVICE,
    "urdf_": {"machine"},
    "console_bridge/": {"machine"},  # urdfdom's logger, silenced
    "mosquitto.h": {"service_mqtt"},
    "openssl/": {"service_http", "service_mqtt", "service"},
    "libpq-fe.h": {"historian", "service_postgres"},
    "protobuf-c/": {"service_sparkplug"},
    "systemd/": {"service_core"},
    "linux/": {"can", "can_io"},
    "sys/": {"can", "can_io", "machine", "tools", "historian"} | SERVICE,
    "netinet/": {"can_io"} | SERVICE,
    "arpa/": {"can_io"} | SERVICE,
    "net/": {"can_io"} | SERVICE,
    "poll.h": {"can", "can_io", "tools", "historian"} | SERVICE,
    "unistd.h": {"can", "can_io", "machine", "tools", "historian"} | SERVICE,
    "fcntl.h": {"can", "can_io", "machine", "tools", "historian"} | SERVICE,
    "signal.h": {"tools", "can_io"} | SERVICE,
    "dirent.h": {"machine", "tools"} | SERVICE,
    "errno.h": {"can", "can_io", "tools", "machine", "historian"} | SERVICE,
    "ifaddrs.h": SERVICE,
    "netdb.h": SERVICE,
    "termios.h": {"tools"},
    "iconv.h": {"can"},
}
# Standard headers kinematics may not use: IO and logging stay out of it.
IO_HEADERS = {"iostream", "fstream", "sstream", "cstdio", "ostream", "istream", "iomanip"}
# Functions still over the bound, and the most lines each may have until it is split: none
# since round 4 (it listed 20 when the check came in). A function that must stay longer (a
# generated table) would be listed here with its length and why.
LONG: dict = {}
# Headers the build generates (CMake's configure_file, protoc-c), and who includes them.
GENERATED = {"toolpose/version.hpp": {"service", "tools"}, "sparkplug_b.pb-c.h": {"service_sparkplug"}}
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
        self.assertTrue(include_problems(tool, '#include "toolpose/service/mqtt.hpp"\n', owners))
        self.assertEqual(include_problems(tool, '#include "toolpose/service/cli.hpp"\n', owners), [])
        self.assertEqual(include_problems(tool, '#include "toolpose/service/historian.hpp"\n', owners), [])
        # The service's rooms: HTTP includes no sink, a sink no HTTP, the core neither.
        http = os.path.join(ROOT, "service", "http", "src", "made_up.cpp")
        self.assertTrue(include_problems(http, '#include "toolpose/service/mqtt.hpp"\n', owners))
        self.assertTrue(include_problems(http, "#include <mosquitto.h>\n", owners))
        self.assertEqual(include_problems(http, '#include "toolpose/service/telemetry.hpp"\n', owners), [])
        shdr = os.path.join(ROOT, "service", "shdr", "src", "made_up.cpp")
        self.assertTrue(include_problems(shdr, '#include "toolpose/service/server.hpp"\n', owners))
        self.assertTrue(include_problems(shdr, '#include "toolpose/service/sparkplug.hpp"\n', owners))
        core = os.path.join(ROOT, "service", "core", "src", "made_up.cpp")
        self.assertTrue(include_problems(core, '#include "toolpose/service/api.hpp"\n', owners))
        self.assertTrue(include_problems(core, '#include "toolpose/service/postgres.hpp"\n', owners))
        sink = os.path.join(ROOT, "service", "historian", "sink", "src", "made_up.cpp")
        self.assertEqual(include_problems(sink, '#include "toolpose/service/spool.hpp"\n', owners), [])
        self.assertEqual(owners["toolpose/service/spool.hpp"], "historian")
        mach = os.path.join(ROOT, "machine", "src", "made_up.cpp")
        self.assertTrue(include_problems(mach, "#include <boost/asio.hpp>\n", owners))
        self.assertEqual(include_problems(mach, '#include "toolpose/kinematics/tree.hpp"\n', owners), [])
        body = "int f(int x) {\n" + "  x += 1;\n" * MAX_LINES + "  return x;\n}\n"
        self.assertTrue(length_problems(kin, body))
        self.assertEqual(length_problems(kin, "int f(int x) {\n  return x;\n}\n"), [])


if __name__ == "__main__":
    unittest.main()
