#!/usr/bin/env bash
# GPS input speed: drivecycle's readers and cleaner (criterion, crates/ingest/benches/clean.rs)
# beside the Python tools that made the reference outputs (gpxpy 1.6.2, pynmea2 1.19.0) parsing
# the same shared files. Needs ../shared beside the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
data=../shared/data
if [ ! -d "$data" ]; then
  echo "skipped: ../shared is absent"
  exit 0
fi
python3 -c 'import gpxpy, pynmea2' 2>/dev/null || pip install -q gpxpy==1.6.2 pynmea2==1.19.0
source scripts/lib-rss.sh
echo "--- python reference parsers (best of 5; each tool in a process of its own, its peak RSS)"
for tool in gpxpy pynmea2; do
python3 - "$data" "$tool" <<'PY'
import resource, sys, time
d, tool = sys.argv[1], sys.argv[2]
def best(f, n=5):
    t = []
    for _ in range(n):
        a = time.perf_counter(); f(); t.append(time.perf_counter() - a)
    return min(t)
def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
if tool == "gpxpy":
    import gpxpy
    gpx = open(f"{d}/gps/gpsbabel_dg100_car.gpx").read()
    t = best(lambda: gpxpy.parse(gpx))
    print(f"gpxpy.parse  gpsbabel_dg100_car.gpx        {t*1e3:8.1f} ms  {len(gpx)/t/1e6:6.1f} MB/s  peak RSS {rss_mb():.1f} MB")
else:
    import pynmea2
    lines = open(f"{d}/gps/gpsbabel_track_nmea_2004.nmea", encoding="latin1").read().splitlines()
    def nmea():
        for l in lines:
            try:
                pynmea2.parse(l, check=True)
            except pynmea2.ParseError:
                pass
    t = best(nmea)
    size = sum(len(l) + 1 for l in lines)
    print(f"pynmea2.parse gpsbabel_track_nmea_2004.nmea  {t*1e3:8.1f} ms  {size/t/1e6:6.1f} MB/s  peak RSS {rss_mb():.1f} MB")
PY
done
echo "--- drivecycle (criterion): read = bytes/s, clean = fixes/s"
bench_rss drivecycle-ingest clean --warm-up-time 1 --measurement-time 3 2>&1 \
  | grep -E '^(gps|derived)/|^(read|clean)/|^peak RSS|time:|thrpt:'
