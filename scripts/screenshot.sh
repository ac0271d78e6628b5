#!/usr/bin/env bash
# Renders an HTML report (hilbench run --html page.html) in headless Chromium and saves a PNG.
#   usage: scripts/screenshot.sh page.html out.png
# Environment: CHROMIUM (default: chromium), WINDOW (default: 1400,3000: width,height in px).
# Needs Debian's chromium package: apt-get install -y chromium
set -euo pipefail
if [ $# -ne 2 ]; then
    echo "usage: $0 page.html out.png" >&2
    exit 2
fi
html=$(realpath "$1")
out=$(realpath -m "$2")
[ -f "$html" ] || { echo "$0: no such file: $1" >&2; exit 1; }
chromium=${CHROMIUM:-chromium}
if ! command -v "$chromium" >/dev/null 2>&1; then
    echo "$0: $chromium not found; install it with: apt-get install -y chromium" >&2
    exit 1
fi
# A fresh profile each time: no state leaks between runs, and nothing is left behind.
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
rm -f "$out"
# No network at all: the page is self-contained, and Chromium's own background fetches
# (QUIC, component updates, sync) are switched off. Its D-Bus complaints on stderr are noise.
timeout 120 "$chromium" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --hide-scrollbars --user-data-dir="$profile" --window-size="${WINDOW:-1400,3000}" \
    --screenshot="$out" "file://$html" 2>/dev/null
if [ ! -s "$out" ]; then
    echo "$0: chromium wrote no screenshot to $out" >&2
    exit 1
fi
echo "$out"
