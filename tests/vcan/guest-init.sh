#!/bin/sh
# PID 1 of the user-mode Linux guest: mounts, CAN modules, loopback, then the vcan test suite.
# Arguments come through the environment the host's runner put on the kernel command line.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
export HOME=/tmp LANG=C.UTF-8
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t tmpfs tmpfs /run 2>/dev/null
ip link set lo up

results="$TOOLPOSE_VCAN_RESULTS"
{
  echo "guest kernel $(uname -r)"
  modules="/usr/lib/uml/modules/$(uname -r)/kernel"
  # can-dev before vcan, or vcan fails on an unknown symbol.
  for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
    insmod "$modules/$m" || echo "insmod $m failed"
  done
  cd "$TOOLPOSE_SOURCE_DIR/tests/vcan" && python3 -m unittest -v vcan_test
  echo $? > "$results/exit-code"
} > "$results/log.txt" 2>&1
sync
halt -f
