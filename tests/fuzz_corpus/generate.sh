#!/usr/bin/env bash
# Regenerates the binary seeds of the fuzz corpus (tests/fuzz.rs): the MCAP recording of a
# 0.25 s servo step. Text seeds are edited by hand; see README.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo run -q -p hilbench-cli --bin hilbench -- run tests/fuzz_corpus/mcap/short_step.toml -q \
    --record tests/fuzz_corpus/mcap/short_step.mcap >/dev/null || test $? = 3
