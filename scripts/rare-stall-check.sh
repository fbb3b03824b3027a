#!/usr/bin/env bash
# The bundled rare-event study, as CI checks it: run with one thread, its outputs must equal the
# committed reports/rare-stall (made with two); then a run killed with SIGKILL during its subset
# simulation and resumed with two threads must give the same bytes again.
# Usage: scripts/rare-stall-check.sh [WORK_DIR]   (needs the release build; about a minute)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-$(mktemp -d)}
mkdir -p "$work"
study=target/release/study
files="summary.json junit.xml index.html samples.csv subset_levels_1.svg subset_scatter_1_clutch_mu.svg"

"$study" run studies/rare-stall.toml --out "$work/one" --threads 1 --quiet
for f in $files; do
  cmp "$work/one/$f" "reports/rare-stall/$f"
done
echo "rare-stall: one thread gives the committed report's bytes"

"$study" run studies/rare-stall.toml --out "$work/killed" --threads 1 --quiet &
pid=$!
journal="$work/killed/samples.journal.subset.csv"
# Wait until the subset journal holds a level or two (its header is line 1).
for _ in $(seq 1 600); do
  if [ -f "$journal" ] && [ "$(wc -l < "$journal")" -gt 4001 ]; then break; fi
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
rows=$(($(wc -l < "$journal") - 1))
[ ! -e "$work/killed/summary.json" ] || { echo "the run ended before the kill"; exit 1; }
"$study" run studies/rare-stall.toml --out "$work/killed" --threads 2 --resume --quiet
for f in $files subset.csv; do
  cmp "$work/killed/$f" "$work/one/$f"
done
echo "rare-stall: killed with $rows subset launches journalled, resumed: the same bytes"
