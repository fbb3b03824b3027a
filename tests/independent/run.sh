#!/usr/bin/env bash
# Independent check of the static characteristic: run the tool on each study under
# tests/independent/studies/ (and the bundled paper study), then recompute every column with
# check_characteristic.py. Exit status is non-zero if any study fails to run or any column's
# maximum relative error exceeds 1e-9.
# Usage: tests/independent/run.sh [OUTROOT]   (default OUTROOT: a fresh mktemp -d under /tmp)
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:-$(mktemp -d /tmp/indep-char.XXXXXX)}"
mkdir -p "$out"
cd "$root" || exit 2

studies=("$root/studies/paper-static.toml" "$here"/studies/*.toml)
fail=0
for st in "${studies[@]}"; do
    name="$(basename "$st" .toml)"
    dir="$out/$name"
    echo "=== $name"
    if ! cargo run --quiet --release -p study -- run "$st" --out "$dir" >"$out/$name.log" 2>&1; then
        echo "  tool FAILED (see $out/$name.log)"; tail -5 "$out/$name.log"; fail=1; continue
    fi
    if ! python3 "$here/check_characteristic.py" "$st" "$dir/characteristic.csv" --show 5; then
        fail=1
    fi
done
echo
if [ "$fail" -eq 0 ]; then echo "ALL OK (outputs in $out)"; else echo "SOME CHECKS FAILED (outputs in $out)"; fi
exit "$fail"
