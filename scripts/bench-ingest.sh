#!/usr/bin/env bash
# ULog read speed, side by side in one run: drivecycle, pyulog 1.3.0 (pip, in a venv under
# target/) and the yule_log 0.4 crate (crates/ulog/benches/ulog.rs), on the largest shared
# log (pyulog_sample.ulg, 4 MB) and on a 110 MB log built from the shared ones by
# scripts/make_big_ulog.sh. Full decode, every-field decode (the ratio against pyulog, which
# decodes every field) and GPS-only MB/s; resynchronisation through a copy of the big log
# whose format definitions are overwritten; samples recovered from a damaged copy; peak
# anonymous and file-backed memory of the `drivecycle ulog` commands and of ULog ingest.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -d ../shared/data/ulog ]; then
    echo "bench-ingest: skipped, ../shared/data/ulog is absent"
    exit 0
fi
shared=$(realpath ../shared/data)
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target}
out=$(mkdir -p "$CARGO_TARGET_DIR/bench-ingest" && realpath "$CARGO_TARGET_DIR/bench-ingest")

venv=$CARGO_TARGET_DIR/bench-venv
if ! "$venv/bin/python" -c "import importlib.metadata as m, sys; sys.exit(m.version('pyulog') != '1.3.0')" 2>/dev/null; then
    echo "installing pyulog 1.3.0 into $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q pyulog==1.3.0
fi

cargo build --release -q -p drivecycle-ingest --examples
cargo build --release -q -p drivecycle-cli
sample=$shared/ulog/pyulog_sample.ulg
big=$out/big.ulg
[ -f "$big" ] || bash scripts/make_big_ulog.sh "$big" 110

# A damaged copy: 4000 bytes overwritten at 400 000 and 37 at 700 000 (as tests/ulog.rs does).
damaged=$out/damaged_sample_log_small.ulg
"$venv/bin/python" - "$shared/ulog/pyulog_sample_log_small.ulg" "$damaged" <<'PY'
import sys
b = bytearray(open(sys.argv[1], 'rb').read())
b[400000:404000] = b'\xa5' * 4000
b[700000:700037] = b'\xa5' * 37
open(sys.argv[2], 'wb').write(b)
PY

# The first 20 MB of the big log with its format definitions overwritten (every `F` message,
# found by walking the headers from byte 16): nothing after them can be decoded, so reading it
# is one long resync. (20 MB, not 110: pyulog gets through such data at about 1 MB/s.)
lost=$out/formats_lost_20mb.ulg
"$venv/bin/python" - "$big" "$lost" <<'PY'
import struct, sys
b = bytearray(open(sys.argv[1], 'rb').read(20_000_000))
pos, first = 16, None
while True:
    size, t = struct.unpack_from('<HB', b, pos)
    if t == ord('F') and first is None:
        first = pos
    if t == ord('A'):
        break
    pos += 3 + size
b[first:pos] = b'\xa5' * (pos - first)
open(sys.argv[2], 'wb').write(b)
PY

echo "== pyulog 1.3.0 (best of 3 runs; 1 run on the big log)"
"$venv/bin/python" - "$sample" "$big" "$damaged" "$shared/ulog/pyulog_sample_log_small.ulg" "$lost" "$out/pyulog.tsv" <<'PY'
import os, resource, sys, time
from pyulog import ULog
gps = ['vehicle_gps_position', 'sensor_gps', 'vehicle_global_position']
def best(f, n):
    # Best wall time and best CPU time of the thread (as the Rust bench measures both).
    b, c = float('inf'), float('inf')
    for _ in range(n):
        t, u = time.perf_counter(), time.thread_time()
        f()
        b, c = min(b, time.perf_counter() - t), min(c, time.thread_time() - u)
    return b, c
tsv = open(sys.argv[6], 'w')
for path in sys.argv[1:3] + sys.argv[5:6]:
    mb = os.path.getsize(path) / 1e6
    n = 3 if mb < 50 else 1
    name = os.path.basename(path)
    whats = [('full decode', lambda: ULog(path)), ('GPS only', lambda: ULog(path, gps))]
    for what, f in whats[:1] if path == sys.argv[5] else whats:
        s, c = best(f, n)
        tsv.write('{}\t{}\t{}\t{}\n'.format(name, what, s, c))
        print('| {:<34} {:>8.1f} {:>14} {:>9.2f} {:>9.0f} {:>9.2f}'.format(name + ': ' + what, mb, 'pyulog 1.3.0', s * 1e3, mb / s, c * 1e3))
    # One process reads the files in turn: its peak so far after each file.
    print('peak RSS pyulog after {}: {:.1f} MB'.format(name, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
tsv.close()
for path in sys.argv[3:5]:
    u = ULog(path)
    n = sum(len(d.data['timestamp']) for d in u.data_list)
    print('| recovery {}: pyulog 1.3.0 {} samples (file_corruption={})'.format(os.path.basename(path), n, u.file_corruption))
PY

echo "== drivecycle and yule_log 0.4 (best of several runs, file memory-mapped)"
# Each bench process's peak RSS follows its rows (scripts/lib-rss.sh).
source scripts/lib-rss.sh
ULOG_BENCH_FILES="$sample:$big" bench_rss drivecycle-ulog ulog 2>/dev/null \
    | grep -E '^\||^peak RSS' | tee "$out/ours.txt" || true
ULOG_BENCH_FILES="$lost" ULOG_BENCH_ONLY_FULL=1 bench_rss drivecycle-ulog ulog 2>/dev/null \
    | grep -E '^\| formats|^peak RSS' | tee -a "$out/ours.txt" || true

# NumPy asks the kernel for huge pages for its large arrays; this crate forbids `unsafe` and
# cannot (madvise), and on this VM a fresh 4 KiB page costs about 3 µs, so writing 100 MB of
# columns into fresh memory costs more than decoding them. glibc can ask for the huge pages
# itself (its hugetlb tunable, madvise mode): the every-field decode again with that setting.
# (pyulog's times do not move with it: 3.10 s against 3.11 s of CPU on the big log.)
GLIBC_TUNABLES=glibc.malloc.hugetlb=1 ULOG_BENCH_FILES="$sample:$big" ULOG_BENCH_ONLY_FULL=1 \
    ULOG_BENCH_EVERY_FIELD=1 bench_rss drivecycle-ulog ulog 2>/dev/null \
    | grep -E '^\| .*every field|^peak RSS' | sed 's/every field/every field (THP)/' | tee -a "$out/ours.txt" || true

echo "== every-field decode against pyulog's full decode (pyulog decodes every field): wall, CPU"
for name in "$(basename "$sample")" big.ulg; do
    for what in "every field" "every field, 1 thread" "every field (THP)"; do
        theirs=$(awk -F'\t' -v n="$name" '$1 == n && $2 == "full decode" {print $3, $4}' "$out/pyulog.tsv")
        ours=$(awk -v n="$name: full decode + $what" 'index($0, "| " n " ") == 1 {print $(NF-2), $NF; exit}' "$out/ours.txt")
        [ -n "$theirs" ] && [ -n "$ours" ] && awk -v t="$theirs" -v o="$ours" -v n="$name, $what" \
            'BEGIN { split(t, a, " "); split(o, b, " ");
                printf "| %-34s pyulog %9.2f ms (CPU %8.2f), drivecycle %8.2f ms (CPU %7.2f): %5.1fx wall, %5.1fx CPU\n",
                    n, a[1] * 1e3, a[2] * 1e3, b[1], b[2], a[1] * 1e3 / b[1], a[2] * 1e3 / b[2] }'
    done
done
theirs=$(awk -F'\t' '$1 == "formats_lost_20mb.ulg" {print $3}' "$out/pyulog.tsv")
ours=$(awk 'index($0, "| formats_lost_20mb.ulg: full decode ") == 1 {print $(NF-2)}' "$out/ours.txt")
[ -n "$theirs" ] && [ -n "$ours" ] && awk -v t="$theirs" -v o="$ours" \
    'BEGIN { printf "| %-34s pyulog %9.2f ms, drivecycle %8.2f ms: %5.1fx (%.0f MB/s)\n", "resync, formats lost", t * 1e3, o, t * 1e3 / o, 20.0 / (o / 1e3) }'
ULOG_BENCH_RECOVERY=1 ULOG_BENCH_FILES="$damaged:$shared/ulog/pyulog_sample_log_small.ulg" \
    bench_rss drivecycle-ulog ulog 2>/dev/null | grep -E '^\| recovery|^peak RSS' || true

echo "== peak memory on the big log: anonymous (heap) and file-backed (mapped log, binary)"
# Polls /proc/PID/status every 20 ms: the peaks of RssAnon and RssFile, and the wall time.
peak_mem() {
    local label=$1 start anon=0 file=0 a f pid rc
    shift
    start=$(date +%s.%N)
    "$@" >/dev/null 2>&1 &
    pid=$!
    while [ -r "/proc/$pid/status" ] && ! grep -q '^State:.*Z' "/proc/$pid/status" 2>/dev/null; do
        a=$(awk '/^RssAnon/ {print $2}' "/proc/$pid/status" 2>/dev/null)
        f=$(awk '/^RssFile/ {print $2}' "/proc/$pid/status" 2>/dev/null)
        [ "${a:-0}" -gt "$anon" ] && anon=$a
        [ "${f:-0}" -gt "$file" ] && file=$f
        sleep 0.02
    done
    rc=0
    wait "$pid" || rc=$?
    awk -v l="$label" -v a="$anon" -v f="$file" -v s="$start" -v e="$(date +%s.%N)" -v rc="$rc" \
        'BEGIN { printf "| %-34s anon %7.1f MB  file-backed %7.1f MB  %6.2f s  exit %d\n", l, a / 1024, f / 1024, e - s, rc }'
}
bin=$CARGO_TARGET_DIR/release/drivecycle
peak_mem "ulog info" "$bin" ulog info "$big"
peak_mem "ulog params" "$bin" ulog params "$big"
peak_mem "ulog messages" "$bin" ulog messages "$big"
peak_mem "ulog csv -m vehicle_gps_position" "$bin" ulog csv "$big" -o "$out/csv" -m vehicle_gps_position
peak_mem "ingest (ULog, streamed)" "$bin" ingest "$big" -o "$out/big_trace.csv"
peak_mem "GPS only, streamed (example)" "$CARGO_TARGET_DIR/release/examples/ulog_gps" "$big"
