#!/usr/bin/env bash
# Runs every test of the workspace, on a fresh machine too. Installs first what the interop tests
# check our formats against: the Python packages of tests/requirements.txt (cantools, mcap,
# mcap-protobuf-support, junitparser, python-can, scipy), and Chromium for the HTML report's
# render test when it can (root with apt-get); without Chromium that one test is skipped, and
# says so. Never set HILBENCH_SKIP_PYTHON here: without Python the interop tests must fail. Then
# the AVR adapter's tests, where simavr and avr-gcc are installed.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1
python3 -m pip install --quiet --root-user-action=ignore -r tests/requirements.txt
if [ ! -x /usr/bin/chromium ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium
    else
        echo "note: /usr/bin/chromium is missing and cannot be installed here; the HTML render test is skipped (apt-get install chromium)" >&2
        export HILBENCH_SKIP_BROWSER=1
    fi
fi
cargo test --workspace --locked
# The AVR adapter (`--dut avr:`) links the system libsimavr, so it is a feature: its tests run
# where simavr and avr-gcc are installed (.ci/run installs them), and are skipped, saying so,
# where they are not.
if [ -f /usr/include/simavr/sim_avr.h ] && command -v avr-gcc >/dev/null 2>&1 && command -v make >/dev/null 2>&1; then
    cargo test -p hilbench-dut -p hilbench-cli --locked --features hilbench-dut/avr,hilbench-cli/avr
else
    echo "note: simavr, avr-gcc or make is missing; the AVR adapter's tests are skipped (apt-get install gcc-avr avr-libc simavr libsimavr-dev libelf-dev make)" >&2
fi
