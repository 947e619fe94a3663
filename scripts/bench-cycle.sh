#!/usr/bin/env bash
# Candidate-search speed of `drivecycle build` on ≥ 10 h of 1 Hz driving (bundled cycles plus the
# shared car GPS traces when ../shared is present, see crates/cycle/benches/common/population.rs):
# one timed 1 000 000-candidate search (wall and CPU time), then criterion's candidates/s for
# 100 000 and 1 000 000 candidates. All default targets, SAFD difference included.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
source scripts/lib-rss.sh
echo "--- one 1 000 000-candidate search (target: < 5 s on 2 cores)"
bench_rss drivecycle-cycle search_1m 2>&1 | grep -E '^(population|search_1m|peak RSS)'
echo "--- criterion: candidates assessed per second"
bench_rss drivecycle-cycle search --warm-up-time 1 2>&1 \
  | grep -E '^(population|[0-9]+ candidates|search/|peak RSS)|time:|thrpt:'
