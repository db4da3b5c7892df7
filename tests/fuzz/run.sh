#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang (ASan + UBSan) and runs each for FUZZ_SECONDS
# (default 60) from seed corpora made of the project's examples and test data. Fails on any crash,
# leak or sanitizer report. Longer runs: FUZZ_SECONDS=3600 tests/fuzz/run.sh; a corpus directory
# that grows between runs: FUZZ_CORPUS=~/toolpose-corpus.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${FUZZ_BUILD_DIR:-build-fuzz}
seconds=${FUZZ_SECONDS:-60}
if [[ ! -f $build/build.ninja ]]; then
  CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTOOLPOSE_FUZZ=ON -DTOOLPOSE_BUILD_TESTS=OFF -DTOOLPOSE_SANITIZE=address,undefined >&2
fi
cmake --build "$build" --target fuzz_candump fuzz_dbc fuzz_eds fuzz_decode fuzz_machine fuzz_urdf fuzz_tools fuzz_http \
  fuzz_sparkplug fuzz_spool fuzz_formation >&2

corpus_root=${FUZZ_CORPUS:-$build/corpus}
seed() {  # seed NAME FILES... : one seed file per line (candump) or per file
  mkdir -p "$corpus_root/$1"
}
seed candump
n=0
for f in examples/recordings/*.log tests/data/*.log; do
  while IFS= read -r line && ((n < 400)); do
    printf '%s' "$line" > "$corpus_root/candump/seed-$n"; n=$((n + 1))
  done < <(head -n 40 "$f")
done
printf '%s' '(1436509052.249713) vcan0 123##1112233' > "$corpus_root/candump/fd"
cp tests/fuzz/corpus/candump/* "$corpus_root/candump/"  # inputs kept from earlier fuzzing
for f in tests/data/candump-styles/*.txt; do  # every style of the real candump
  head -n 3 "$f" | tail -n 1 > "$corpus_root/candump/style-$(basename "$f" .txt)"
done
printf '%s' ' (2015-07-10 08:17:32.249713)  vcan0  123   [2]  remote request' > "$corpus_root/candump/human"
seed dbc
cp examples/*.dbc tests/data/*.dbc "$corpus_root/dbc/" 2>/dev/null || true
cp tests/data/dbc-corpus/_*.dbc tests/data/dbc-corpus/honda*.dbc "$corpus_root/dbc/"
seed eds
for f in examples/machines/drives/*; do  # the first byte picks the node id
  { printf '\001'; cat "$f"; } > "$corpus_root/eds/$(basename "$f").seed"
done
for f in tests/data/bad/canopen/*.eds tests/data/bad/canopen/*.dcf; do
  { printf '\002'; cat "$f"; } > "$corpus_root/eds/bad-$(basename "$f").seed"
done
seed decode
for f in examples/mill-turn.dbc tests/data/mixed.dbc; do
  { cat "$f"; printf '\0\x80\x1a\x06\x00\x27\x00\x00\x00'; } > "$corpus_root/decode/$(basename "$f").seed"
done
seed machine
cp examples/machines/*.json "$corpus_root/machine/"
seed urdf
cp tests/data/urdf/*.urdf tests/data/bad/urdf/*.urdf "$corpus_root/urdf/"
seed tools
cp examples/machines/*.tbl tests/data/tools/*.tbl "$corpus_root/tools/"
seed http
for target in / /api/v1/pose /api/v1/axes /api/v1/machine "/api/v1/poses?from=1&count=5" /healthz /metrics; do
  printf 'GET %s HTTP/1.1\r\nHost: x\r\n\r\n' "$target" > "$corpus_root/http/$(echo "$target" | tr -c 'a-z0-9' _)"
done
printf 'HEAD /api/v1/pose HTTP/1.1\r\nHost: x\r\nLast-Event-ID: 5\r\n\r\n' > "$corpus_root/http/head"
body='{"offset": [0, 0, 12.5], "pocket": 2, "diameter": 6, "comment": "drill"}'
printf 'PUT /api/v1/tools/4 HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n%s' \
  "${#body}" "$body" > "$corpus_root/http/put-tool-entry"
printf 'PUT /api/v1/tool HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 13\r\n\r\n{"number": 3}' \
  > "$corpus_root/http/put-tool"
printf 'DELETE /api/v1/tools/3 HTTP/1.1\r\nHost: x\r\n\r\n' > "$corpus_root/http/delete-tool"

# Sparkplug: a rebirth command as Tahu encodes it, and one with every value type.
mkdir -p "$corpus_root/sparkplug"
printf '\x08\x01\x12\x1a\x0a\x14Node Control/Rebirth\x20\x0b\x70\x01' > "$corpus_root/sparkplug/rebirth"
printf '\x08\x01\x12\x09\x0a\x01x\x10\x03\x20\x0a\x69\x00\x00\x00\x00\x00\x00\xf0\x3f\x18\x07' \
  > "$corpus_root/sparkplug/double"

# The spool: a whole segment (a run and two batches) and the same with its last record torn.
mkdir -p "$corpus_root/spool"
cp tests/fuzz/corpus/spool/* "$corpus_root/spool/"

# Pose formation: a bursty bus of three drives at 1 kHz (80 µs apart), and the same with
# delays of up to 400 µs, each formed at once (head 2) and with the first frames held (head 17)
# (records: axis, step in µs; see fuzz_formation.cpp).
mkdir -p "$corpus_root/formation"
cp tests/fuzz/corpus/formation/* "$corpus_root/formation/"
python3 - "$corpus_root/formation" <<'PY'
import random, struct, sys
for name, jitter, head in (("bursty", 0, 2), ("delayed", 400, 2), ("bursty-held", 0, 17),
                           ("delayed-held", 400, 17)):
    rng, out, t = random.Random(1), bytearray([head]) + struct.pack("<H", 20000), 0
    for k in range(300):
        for axis in range(3):
            want = k * 1000 + axis * 80 + rng.randint(0, jitter)
            step, t = max(0, want - t), t + max(0, want - t)
            out += bytes([axis]) + struct.pack("<h", step)
    open(f"{sys.argv[1]}/{name}", "wb").write(out)
PY

# One harness per core at a time (FUZZ_JOBS, default nproc): each runs its full FUZZ_SECONDS.
run_one() {
  local target=$1
  # urdfdom leaks the model it was building when a URDF fails to parse (its error paths drop
  # links that point at each other); toolpose then exits with the error. Our own code unlinks
  # what parses (machine/src/urdf.cpp), so leaks stay checked everywhere else.
  local leaks=1
  [[ $target == urdf ]] && leaks=0
  if ! ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=$leaks \
      "$build/tests/fuzz/fuzz_$target" -max_total_time="$seconds" -max_len=16384 -timeout=10 \
      -detect_leaks=$leaks \
      -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$build/artifacts/$target/" \
      "$corpus_root/$target" > "$build/artifacts/$target.log" 2>&1; then
    echo "FAIL: fuzz_$target found a problem:"; tail -n 60 "$build/artifacts/$target.log"
    return 1
  fi
  echo "fuzz_$target: ${seconds}s"
  grep -E "^stat::number_of_executed_units|^Done" "$build/artifacts/$target.log" | tail -n 2
}

mkdir -p "$build/artifacts"
jobs_max=${FUZZ_JOBS:-$(nproc)}
targets=(candump dbc eds decode machine urdf tools http sparkplug spool formation)
for target in "${targets[@]}"; do mkdir -p "$build/artifacts/$target"; done
for target in "${targets[@]}"; do
  while (( $(jobs -rp | wc -l) >= jobs_max )); do wait -n || true; done
  rm -f "$build/artifacts/$target.failed"
  { run_one "$target" || touch "$build/artifacts/$target.failed"; } &
done
wait
status=0
for target in "${targets[@]}"; do
  [[ -e $build/artifacts/$target.failed ]] && status=1
done
exit $status
