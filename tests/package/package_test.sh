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
         ./usr/share/man/man1/toolposed.1 ./usr/share/toolpose/examples/machines/mill-turn-xyc.json; do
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
size=$(stat -c %s "$work/deb/usr/bin/toolposed")
echo "package $(basename "$deb"): $(stat -c %s "$deb") bytes; toolposed $size bytes; Depends: $depends"
echo "package $(basename "$dev"): $(stat -c %s "$dev") bytes"
echo "PASS"
