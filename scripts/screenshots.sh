#!/usr/bin/env bash
# Renders the HTML report of one run of each rig (servo, elbow, CPM) with headless Chromium into
# docs/screenshots/*.png: the top of each page (header, verdict, tables) and its first case's
# plots, as a person opening the page sees them.
#   usage: scripts/screenshots.sh [HILBENCH] [OUTDIR]
#     HILBENCH: the binary (default target/release/hilbench); OUTDIR: default docs/screenshots.
# Needs Debian's chromium (apt-get install -y chromium); fails if it is missing or writes no PNG.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/hilbench}
out=${2:-docs/screenshots}
[ -x "$bin" ] || { echo "$0: no hilbench binary at $bin (cargo build --release)" >&2; exit 1; }
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# name, window height (px), then the run's arguments. One trial per case keeps the runs short;
# the CPM page shows one case (--case 0) so that its first case's plots are near the top.
shots=(
    "servo 4300 scenarios/servo/step.toml --trials 1"
    "elbow 4500 scenarios/elbow/table5_ps_m60.toml --trials 1"
    "cpm 3400 scenarios/cpm/tuned_750.toml --case 0"
)
for shot in "${shots[@]}"; do
    read -r name height args <<<"$shot"
    # shellcheck disable=SC2086 # the arguments are words
    code=0
    "$bin" run $args -q --html "$work/$name.html" >/dev/null || code=$?
    # 0 (pass) and 3 (a graded failure) both write the page.
    if [ "$code" -ne 0 ] && [ "$code" -ne 3 ]; then
        echo "$0: hilbench run $args exited $code" >&2
        exit 1
    fi
    WINDOW="1400,$height" CHROMIUM="${CHROMIUM:-/usr/bin/chromium}" \
        scripts/screenshot.sh "$work/$name.html" "$out/$name.png" >/dev/null
    echo "$out/$name.png"
done
