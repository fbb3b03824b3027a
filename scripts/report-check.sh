#!/usr/bin/env bash
# A bundled study as CI checks it: run with one thread, its outputs must equal the committed
# report (made with two); then a run killed with SIGKILL once its journal holds ROWS lines and
# resumed with two threads must give the same bytes again.
# Usage: scripts/report-check.sh STUDY REPORT_DIR JOURNAL ROWS WORK_DIR FILE... [-- FILE...]
#   e.g. scripts/report-check.sh studies/tune-decoupling.toml reports/tune-decoupling \
#          tuning.journal.csv 40 /tmp/w summary.json best.toml
# (needs the release build). The files are compared after both runs (those after `--`, which the
# report does not commit, only between the two runs); WORK_DIR gets one/ and killed/.
set -euo pipefail
cd "$(dirname "$0")/.."
study_file=$1 report=$2 journal_name=$3 rows=$4 work=$5
shift 5
files=() also=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do files+=("$1"); shift; done
[ $# -gt 0 ] && shift
also=("$@")
mkdir -p "$work"
study=target/release/study
name=$(basename "$study_file" .toml)

"$study" run "$study_file" --out "$work/one" --threads 1 --quiet >/dev/null 2>&1 || [ $? -eq 1 ]
for f in "${files[@]}"; do
  cmp "$work/one/$f" "$report/$f"
done
echo "$name: one thread gives the committed report's bytes"

"$study" run "$study_file" --out "$work/killed" --threads 1 --quiet >/dev/null 2>&1 &
pid=$!
journal="$work/killed/$journal_name"
for _ in $(seq 1 600); do
  if [ -f "$journal" ] && [ "$(wc -l < "$journal")" -gt "$rows" ]; then break; fi
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
kept=$(($(wc -l < "$journal") - 1))
[ ! -e "$work/killed/summary.json" ] || { echo "$name: the run ended before the kill"; exit 1; }
"$study" run "$study_file" --out "$work/killed" --threads 2 --resume --quiet >/dev/null 2>&1 || [ $? -eq 1 ]
for f in "${files[@]}" "${also[@]}"; do
  cmp "$work/killed/$f" "$work/one/$f"
done
echo "$name: killed with $kept journal rows, resumed: the same bytes"
