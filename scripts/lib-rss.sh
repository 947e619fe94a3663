# Sourced by the bench scripts (not a bench itself: scripts/bench.sh runs scripts/bench-*.sh).
# bench_rss PACKAGE BENCH [ARGS...]: builds the bench target, runs its executable under GNU time
# with ARGS after `--bench`, and prints `peak RSS BENCH: N MB` after its own output: the peak
# resident memory of that process (criterion's bookkeeping included), not of cargo.
# peak_kb FILE CMD...: runs CMD under GNU time and writes its peak RSS, kB, into FILE.
peak_kb() {
  local f=$1
  shift
  [ -x /usr/bin/time ] || { echo "peak_kb: needs GNU time (/usr/bin/time)" >&2; return 1; }
  /usr/bin/time -f '%M' -o "$f" "$@"
}

bench_rss() {
  local pkg=$1 bench=$2 exe
  shift 2
  exe=$(cargo bench -q -p "$pkg" --bench "$bench" --no-run --message-format=json 2>/dev/null |
    python3 -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == sys.argv[1]:
        print(m["executable"])' "$bench" | tail -1)
  [ -n "$exe" ] || { echo "bench_rss: no executable for $pkg --bench $bench" >&2; return 1; }
  local t
  t=$(mktemp)
  peak_kb "$t" "$exe" --bench "$@"
  awk -v b="$bench" '{ printf "peak RSS %s: %.1f MB\n", b, $1 / 1024 }' "$t"
  rm -f "$t"
}
