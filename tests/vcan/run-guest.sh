#!/usr/bin/env bash
# Boots a user-mode Linux guest (the host kernel has no CAN) and runs the vcan test suite in it:
# the host's root filesystem over hostfs, the CAN modules of the UML package loaded with insmod,
# vcan0 created by the tests. Prints the guest's log (pass/fail per test) and exits with its status.
# TOOLPOSE_SKIP_VCAN=1 turns it off deliberately (reported as skipped, exit 77).
set -uo pipefail
if [[ ${TOOLPOSE_SKIP_VCAN:-0} == 1 ]]; then
  echo "vcan tests skipped: TOOLPOSE_SKIP_VCAN=1"
  exit 77
fi
: "${TOOLPOSED:?}" "${TOOLPOSE:?}" "${TOOLPOSE_SOURCE_DIR:?}" "${VCAN_PROBE:?}" "${TOOLPOSE_VCAN_RESULTS:?}"
kernel=$(command -v linux.uml || true)
if [[ -z $kernel ]]; then
  echo "FAIL: user-mode Linux is not installed (Debian package user-mode-linux; scripts/install-deps installs it)." >&2
  echo "Set TOOLPOSE_SKIP_VCAN=1 to skip the real SocketCAN tests deliberately." >&2
  exit 1
fi
# The guest's kernel version and module folder are discovered, never hard-coded.
version=$("$kernel" --version 2>/dev/null | head -n1 | tr -d '[:space:]')
modules=/usr/lib/uml/modules/$version
if [[ -z $version || ! -d $modules ]]; then
  version=$(ls /usr/lib/uml/modules | sort -V | tail -n1)
  modules=/usr/lib/uml/modules/$version
fi
for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
  if [[ ! -f $modules/kernel/$m ]]; then
    echo "FAIL: $modules/kernel/$m is missing: this user-mode-linux has no CAN modules" >&2
    exit 1
  fi
done
for tool in cansend candump canplayer cangen insmod ip; do
  command -v "$tool" >/dev/null || { echo "FAIL: $tool is not installed" >&2; exit 1; }
done

results=$TOOLPOSE_VCAN_RESULTS
rm -rf "$results" && mkdir -p "$results"
init="$TOOLPOSE_SOURCE_DIR/tests/vcan/guest-init.sh"
echo "booting $kernel (modules $modules)"
start=$(date +%s)
# Variables after the kernel options reach init's environment.
timeout 900 "$kernel" mem=1024M root=/dev/root rootfstype=hostfs rootflags=/ rw init="$init" \
  con=null con0=fd:0,fd:1 \
  TOOLPOSED="$TOOLPOSED" TOOLPOSE="$TOOLPOSE" TOOLPOSE_SOURCE_DIR="$TOOLPOSE_SOURCE_DIR" \
  VCAN_PROBE="$VCAN_PROBE" TOOLPOSE_VCAN_RESULTS="$results" \
  </dev/null >"$results/console.txt" 2>&1
status=$?
echo "guest ran $(( $(date +%s) - start )) s (kernel exit $status)"
cat "$results/log.txt" 2>/dev/null || { echo "FAIL: the guest wrote no log; console:"; tail -n 40 "$results/console.txt"; exit 1; }
[[ -f $results/exit-code ]] || { echo "FAIL: the guest did not finish the suite; console:"; tail -n 40 "$results/console.txt"; exit 1; }
exit "$(cat "$results/exit-code")"
