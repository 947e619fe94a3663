#!/usr/bin/env bash
# Writes the seed corpora fuzz/corpus/TARGET/ from the real files in ../shared (beside the
# checkout), each cut to a few KB: the first lines of text files, the first messages of MCAP
# files (re-written whole by examples/cut_mcap.rs, since a byte cut loses the footer). The
# corpora are generated, not committed. Usage: fuzz/make_corpus.sh [SHARED_DIR]
set -euo pipefail
cd "$(dirname "$0")"
shared=${1:-../../shared}
data=$shared/data
if [ ! -d "$data" ]; then
  echo "make_corpus: $data not found; nothing to seed from" >&2
  exit 1
fi
# Seeds stay under the fuzzers' -max_len (scripts/fuzz.sh), so libFuzzer never truncates them.
max=4000

# put TARGET FILE LINES: the first LINES lines of FILE, at most $max bytes, cut at a line end,
# named by content hash (so duplicates collapse).
put() {
  local target=$1 file=$2 lines=$3 tmp
  tmp=$(mktemp)
  head -n "$lines" "$file" | head -c "$max" >"$tmp"
  if [ "$(wc -c <"$tmp")" -ge "$max" ]; then
    # Drop the partial last line.
    python3 - "$tmp" <<'PY'
import sys
p = sys.argv[1]
b = open(p, "rb").read()
i = b.rfind(b"\n")
open(p, "wb").write(b[: i + 1] if i >= 0 else b)
PY
  fi
  if [ -s "$tmp" ]; then
    mv "$tmp" "corpus/$target/$(sha1sum "$tmp" | cut -c1-16)"
  else
    rm -f "$tmp"
  fi
}

rm -rf corpus
mkdir -p corpus/{ulog,gpx,nmea,gpscsv,mcap,cycle_csv,vehicle}

# ULog: of each log, two small sound logs cut out of it by crates/ulog/examples/cut_ulog.rs
# (the definitions of 3-4 topics, GPS first, their subscriptions and first samples, a few
# info, parameter, logged-string, sync and dropout messages; 0.3-4 KB), and its first 4000
# bytes (header and definitions only: a PX4 log's definitions run to 20-35 KB, so a plain cut
# never reaches the data section, and 16 KB cuts made the target 6x slower for that).
cargo build -q --manifest-path ../Cargo.toml -p drivecycle-ulog --example cut_ulog
cut_ulog=$(cd .. && cargo metadata -q --format-version 1 --no-deps |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/debug/examples/cut_ulog
for f in "$data"/ulog/*.ulg "$data"/derived/*.ulg; do
  b=$(basename "$f" .ulg)
  head -c "$max" "$f" >corpus/ulog/"$b.head"
  "$cut_ulog" "$f" corpus/ulog/"$b.gps3" 3 3 0 >/dev/null
  "$cut_ulog" "$f" corpus/ulog/"$b.more4" 4 2 3 >/dev/null
done
for f in "$data"/gps-corpus/reference/*.gpx "$data"/gps/*.gpx; do put gpx "$f" 80; done
for f in "$data"/gps-corpus/reference/*.nmea "$data"/gps/*.nmea "$data"/gps-corpus/reference/track/*.txt; do
  put nmea "$f" 40
done
for f in "$data"/gps-corpus/reference/*.csv "$data"/gps-corpus/reference/track/*.CSV \
  "$data"/gps-corpus/reference/track/utm_subsecond_track.csv "$data"/gps/*.csv "$data"/gps/*.txt; do
  put gpscsv "$f" 40
done
for f in "$shared"/cycles/*.csv; do put cycle_csv "$f" 60; done
for f in ../vehicles/*.toml; do
  put vehicle "$f" 400
  # The same without comments: the keys closer together, so mutations hit them more often.
  tmp=$(mktemp)
  grep -v '^[[:space:]]*#' "$f" | sed 's/[[:space:]]*#.*//' >"$tmp"
  put vehicle "$tmp" 400
  rm -f "$tmp"
done

cargo build -q --example cut_mcap
cut=target/debug/examples/cut_mcap
for f in "$data"/mcap/*.mcap "$data"/derived/*.mcap; do
  for n in 3 12; do
    for layout in plain chunked; do
      tmp=$(mktemp)
      if $cut "$f" "$tmp" "$n" "$layout" >/dev/null 2>&1 && [ "$(wc -c <"$tmp")" -le "$max" ]; then
        mv "$tmp" "corpus/mcap/$(sha1sum "$tmp" | cut -c1-16)"
      else
        rm -f "$tmp"
      fi
    done
  done
done
# MCAP files that are small already, as they are (one is deliberately broken).
for f in "$data"/mcap/*.mcap; do
  if [ "$(wc -c <"$f")" -le "$max" ]; then cp "$f" "corpus/mcap/$(sha1sum "$f" | cut -c1-16)"; fi
done

for d in corpus/*; do
  echo "$d: $(ls "$d" | wc -l) files, $(du -sk "$d" | cut -f1) KB"
done
