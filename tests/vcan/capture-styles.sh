#!/usr/bin/env bash
# Regenerates tests/data/candump-styles/: boots the user-mode Linux guest, plays one set of frames
# on vcan0 while the real candump of can-utils records them in every output style at once, and
# copies the captures back. Run by hand when the fixtures need renewing; the tests only read them.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$(cd "$here/../data/candump-styles" && pwd)
kernel=$(command -v linux.uml)
work=$(mktemp -d /tmp/toolpose-capture.XXXXXX)
cp "$here/../data/candump-styles/played.log" "$work/"
timeout 300 "$kernel" mem=512M root=/dev/root rootfstype=hostfs rootflags=/ rw \
  init="$here/capture-styles-guest.sh" con=null con0=fd:0,fd:1 CAPTURE_DIR="$work" \
  </dev/null >"$work/console.txt" 2>&1 || true
cat "$work/guest.txt"
[[ -f $work/done ]] || { tail -n 30 "$work/console.txt"; exit 1; }
for f in "$work"/*.txt; do
  case $(basename "$f") in console.txt|guest.txt) continue ;; esac
  cp "$f" "$out/"
done
echo "captures copied to $out"
