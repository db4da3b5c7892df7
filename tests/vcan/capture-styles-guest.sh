#!/bin/sh
# PID 1 of the capture guest (see capture-styles.sh): vcan0, one candump per style, canplayer.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
cd "$CAPTURE_DIR"
{
  modules="/usr/lib/uml/modules/$(uname -r)/kernel"
  for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
    insmod "$modules/$m" || echo "insmod $m failed"
  done
  ip link add dev vcan0 type vcan && ip link set vcan0 mtu 72 && ip link set vcan0 up
  # Every style listens at once, so all of them see the same frames with the same kernel times.
  # Error frames reach candump only with an error mask (#FFFFFFFF) in its filter.
  i=vcan0,0:0,#FFFFFFFF
  candump -L "$i" > log.txt &
  candump "$i" > default.txt &
  candump -ta "$i" > ta.txt &
  candump -td "$i" > td.txt &
  candump -tz "$i" > tz.txt &
  candump -tA "$i" > tA.txt &
  candump -x "$i" > x.txt &
  candump -a "$i" > a.txt &
  candump -e "$i" > e.txt &
  candump -8 "$i" > dlc8.txt &
  candump -ta -x -e -a "$i" > ta-x-e-a.txt &
  sleep 2
  canplayer -I played.log vcan0=can0
  sleep 1
  kill -INT $(jobs -p) 2>/dev/null
  sleep 1
  wc -l *.txt
  touch done
} > guest.txt 2>&1
sync
halt -f
