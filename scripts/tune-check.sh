#!/usr/bin/env bash
# The bundled tuning study, as CI checks it: run with one thread, its outputs must equal the
# committed reports/tune-decoupling (made with two); then a run killed with SIGKILL during its
# search and resumed with two threads must give the same bytes again. (The re-validation's
# index.html names its output folder, so it is not compared; its summary.json and junit.xml are.)
# Usage: scripts/tune-check.sh [WORK_DIR]   (needs the release build; about a minute)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-$(mktemp -d)}
mkdir -p "$work"
study=target/release/study
files="summary.json candidates.csv best.toml junit.xml index.html tuning_convergence.svg tuning_pareto.svg revalidation/summary.json revalidation/junit.xml revalidation/fan_engine_speed.svg"

"$study" run studies/tune-decoupling.toml --out "$work/one" --threads 1 --quiet
for f in $files; do
  cmp "$work/one/$f" "reports/tune-decoupling/$f"
done
echo "tune-decoupling: one thread gives the committed report's bytes"

"$study" run studies/tune-decoupling.toml --out "$work/killed" --threads 1 --quiet &
pid=$!
journal="$work/killed/tuning.journal.csv"
# Wait until the journal holds 40 candidates (its header is line 1).
for _ in $(seq 1 600); do
  if [ -f "$journal" ] && [ "$(wc -l < "$journal")" -gt 40 ]; then break; fi
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
rows=$(($(wc -l < "$journal") - 1))
[ ! -e "$work/killed/summary.json" ] || { echo "the run ended before the kill"; exit 1; }
"$study" run studies/tune-decoupling.toml --out "$work/killed" --threads 2 --resume --quiet
for f in $files; do
  cmp "$work/killed/$f" "$work/one/$f"
done
echo "tune-decoupling: killed with $rows candidates journalled, resumed: the same bytes"
