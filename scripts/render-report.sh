#!/usr/bin/env bash
# Renders a report's index.html in headless Chromium to a PNG, as a reader sees it, and fails
# if the page references a file that does not exist or Chromium reports an error loading it.
# Installs Debian's chromium package when it is missing.
# Usage: scripts/render-report.sh REPORT_DIR [OUT.png]
set -euo pipefail
dir=$(cd "${1:?usage: render-report.sh REPORT_DIR [OUT.png]}" && pwd)
png=${2:-$dir/index.png}
if ! command -v chromium >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq chromium >/dev/null
fi
# Every SVG must be well-formed XML.
python3 - "$dir" <<'PY'
import glob, sys, xml.etree.ElementTree as ET
files = glob.glob(sys.argv[1] + "/*.svg")
for f in files:
    ET.parse(f)
print(f"{len(files)} SVG files are well-formed XML")
PY
# Every local src/href must exist.
missing=0
for ref in $(grep -oE '(src|href)="[^"#]+"' "$dir/index.html" | sed -E 's/^(src|href)="//; s/"$//'); do
    case "$ref" in http:*|https:*) echo "external reference: $ref"; missing=1; continue;; esac
    [ -e "$dir/$ref" ] || { echo "missing: $ref"; missing=1; }
done
[ "$missing" = 0 ] || exit 1
profile=$(mktemp -d)
log=$(mktemp)
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$profile" --hide-scrollbars --window-size=1400,6000 \
    --enable-logging=stderr --v=0 \
    --screenshot="$png" "file://$dir/index.html" 2>"$log" || { cat "$log"; exit 1; }
rm -rf "$profile"
if grep -E "ERR_FILE_NOT_FOUND|Failed to load resource|Uncaught" "$log"; then
    echo "chromium reported errors loading $dir/index.html"; exit 1
fi
[ -s "$png" ] || { echo "no screenshot written"; exit 1; }
echo "rendered $dir/index.html to $png"
