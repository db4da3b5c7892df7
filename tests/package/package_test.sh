#!/usr/bin/env bash
# The install and the package, as users get them: `cmake --install` into a fresh prefix, an
# outside project built against it with find_package(toolpose), and `cpack -G DEB`, whose contents
# and dependencies are checked.
set -euo pipefail
: "${BUILD_DIR:?}" "${SOURCE_DIR:?}"
work=$(mktemp -d /tmp/toolpose-package.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

echo "== cmake --install"
cmake --install "$BUILD_DIR" --prefix "$work/prefix" --strip >/dev/null
for f in bin/toolpose bin/toolposed lib/cmake/toolpose/toolposeConfig.cmake lib/libtoolpose_machine.a \
         include/toolpose/machine/pose.hpp include/toolpose/can/socketcan_source.hpp \
         lib/systemd/system/toolposed.service share/man/man1/toolpose.1 share/man/man1/toolposed.1 \
         share/toolpose/examples/machines/mill-turn-xyc.json share/toolpose/examples/recordings/circle.log; do
  [[ -e $work/prefix/$f ]] || fail "cmake --install did not install $f"
done
grep -q "^ExecStart=$work/prefix/bin/toolposed " "$work/prefix/lib/systemd/system/toolposed.service" ||
  fail "the installed unit does not start the installed toolposed"
# The unit's documentation is what the install put there.
doc=$(sed -n 's|^Documentation=.*file://\([^ ]*\).*|\1|p' "$work/prefix/lib/systemd/system/toolposed.service")
[[ $doc == "$work/prefix/share/doc/toolpose/README.md" && -f $doc ]] || fail "the unit's Documentation= ($doc) is not installed"
[[ -f $work/prefix/share/doc/toolpose/copyright ]] || fail "no copyright file installed"
# Man pages: a name in NAME (help2man's --name), and one page per subcommand with its options.
for page in toolpose toolposed toolpose-fk toolpose-dh toolpose-replay toolpose-decode toolpose-sim toolpose-mtconnect-devices; do
  f=$work/prefix/share/man/man1/$page.1
  [[ -f $f ]] || fail "no man page $page(1)"
  name=$(sed -n '/^\.SH NAME/{n;p;q}' "$f")
  [[ $name == "$page \\- "* && $name != *"???"* ]] || fail "$page(1) NAME is '$name'"
done
grep -q '\\-\\-format' "$work/prefix/share/man/man1/toolpose-replay.1" || fail "toolpose-replay(1) lacks --format"
grep -q '\\-\\-fault' "$work/prefix/share/man/man1/toolpose-sim.1" || fail "toolpose-sim(1) lacks --fault"
grep -q 'toolpose-replay' "$work/prefix/share/man/man1/toolpose.1" || fail "toolpose(1) does not point to toolpose-replay(1)"
# Each page as man renders it, in the C locale and in UTF-8: no `???` where the --help text had
# a character help2man could not read (its em dashes).
for page in toolpose toolposed toolpose-replay; do
  for loc in C C.UTF-8; do
    shown=$(LC_ALL=$loc MANWIDTH=100 man -l "$work/prefix/share/man/man1/$page.1" 2>&1) ||
      fail "man -l cannot render $page(1): $shown"
    [[ $shown != *"???"* ]] || fail "$page(1) shows ??? (LC_ALL=$loc): $(grep -m1 -F '???' <<<"$shown")"
  done
done
# The static libraries lose their debug info with --strip, as the programs do (each was up to 96 MB).
# What stays is code and symbols: the service's Beast server, with its sessions for plain TCP and
# for TLS, is most of its 16 MB (a section and a long template name per function).
max_static_lib=$((24 * 1024 * 1024))
for lib in "$work"/prefix/lib/libtoolpose_*.a; do
  size=$(stat -c %s "$lib")
  ((size < max_static_lib)) || fail "$(basename "$lib") is $size bytes installed with --strip"
  readelf --debug-dump=info "$lib" 2>/dev/null | grep -q DW_TAG_compile_unit && fail "$(basename "$lib") keeps debug info"
done
total=$(du -sk "$work/prefix" | cut -f1)
((total < 40 * 1024)) || fail "the --strip install is $total KiB"
echo "install: $total KiB in all"
"$work/prefix/bin/toolpose" --version | grep -q '^toolpose ' || fail "installed toolpose --version"

echo "== an outside project with find_package(toolpose)"
cmake -S "$SOURCE_DIR/tests/package/consumer" -B "$work/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer" >/dev/null
out=$("$work/consumer/consumer")
[[ $out == "mill-turn-xyc 5 -40 0" ]] || fail "consumer printed '$out'"

echo "== cpack -G DEB"
(cd "$work" && cpack -G DEB --config "$BUILD_DIR/CPackConfig.cmake" >/dev/null)
deb=$(ls "$work"/toolpose_*.deb)
dev=$(ls "$work"/toolpose-dev_*.deb)
contents=$(dpkg-deb -c "$deb")
for f in ./usr/bin/toolpose ./usr/bin/toolposed ./usr/lib/systemd/system/toolposed.service \
         ./usr/share/man/man1/toolposed.1 ./usr/share/man/man1/toolpose-replay.1 \
         ./usr/share/doc/toolpose/copyright ./usr/share/doc/toolpose/README.md \
         ./usr/share/toolpose/examples/machines/mill-turn-xyc.json; do
  grep -q " $f\$" <<<"$contents" || fail "the package lacks $f"
done
grep -q "\.a\$" <<<"$contents" && fail "the programs' package carries static libraries"
dev_contents=$(dpkg-deb -c "$dev")
for f in ./usr/lib/cmake/toolpose/toolposeConfig.cmake ./usr/lib/libtoolpose_kinematics.a ./usr/include/toolpose/machine/pose.hpp; do
  grep -q " $f\$" <<<"$dev_contents" || fail "the -dev package lacks $f"
done
grep -q "libeigen3-dev" <<<"$(dpkg-deb -f "$dev" Depends)" || fail "toolpose-dev does not depend on Eigen"
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libc6 libstdc++6 zlib1g; do
  grep -q "$lib" <<<"$depends" || fail "Depends ($depends) lacks $lib"
done
dpkg-deb -x "$deb" "$work/deb"
file "$work/deb/usr/bin/toolposed" | grep -q "stripped" || fail "toolposed in the package has symbols"
file "$work/deb/usr/bin/toolposed" | grep -q "not stripped" && fail "toolposed in the package is not stripped"
grep -q "^ExecStart=/usr/bin/toolposed " "$work/deb/usr/lib/systemd/system/toolposed.service" ||
  fail "the packaged unit does not start /usr/bin/toolposed"
grep -q "^DynamicUser=yes" "$work/deb/usr/lib/systemd/system/toolposed.service" || fail "the unit lost DynamicUser"
grep -q "^Documentation=man:toolposed(1) file:///usr/share/doc/toolpose/README.md$" "$work/deb/usr/lib/systemd/system/toolposed.service" ||
  fail "the packaged unit's Documentation= is not the packaged README"
# The sizes the installation guide states are the sizes of these packages (within 15 %).
readme_size() { grep -o "$1" "$SOURCE_DIR/docs/guides/install.md" | head -1 | grep -o '[0-9.]* MB' | cut -d' ' -f1; }
check_size() {  # FILE STATED_MB
  local bytes=$1 stated=$2
  [[ -n $stated ]] || fail "docs/guides/install.md states no size for $(basename "$3")"
  awk -v b="$bytes" -v s="$stated" 'BEGIN { m = b / 1e6; exit !(m > 0.85 * s && m < 1.15 * s) }' ||
    fail "$(basename "$3") is $bytes bytes; docs/guides/install.md says about $stated MB"
}
check_size "$(stat -c %s "$deb")" "$(readme_size 'binaries stripped, about [0-9.]* MB')" "$deb"
check_size "$(stat -c %s "$dev")" "$(readme_size 'toolpose-dev` ([^)]*about [0-9.]* MB')" "$dev"
dpkg-deb -c "$dev" | awk -v max="$max_static_lib" '/\.a$/ && $3 > max { print; bad = 1 } END { exit bad }' ||
  fail "toolpose-dev carries a static library over $((max_static_lib / 1024 / 1024)) MB"
size=$(stat -c %s "$work/deb/usr/bin/toolposed")
echo "package $(basename "$deb"): $(stat -c %s "$deb") bytes; toolposed $size bytes; Depends: $depends"
echo "package $(basename "$dev"): $(stat -c %s "$dev") bytes"
echo "PASS"
