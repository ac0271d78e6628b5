#!/usr/bin/env bash
# Regenerates the binary seeds of the fuzz corpus (tests/fuzz.rs): the MCAP recording of a
# 0.25 s servo step (short_step_protobuf.mcap; short_step.mcap is its JSON form). Text seeds are
# edited by hand; see README.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo run -q -p hilbench-cli --bin hilbench -- run tests/fuzz_corpus/mcap/short_step.toml -q \
    --record tests/fuzz_corpus/mcap/short_step_protobuf.mcap >/dev/null || test $? = 3
# The JSON seed (JSON messages, as recordings were before protobuf): kept as committed, since
# harness/cli/tests/replay.rs replays it as a recording made before; to regenerate it:
#   hilbench run tests/fuzz_corpus/mcap/short_step.toml -q --record-format json \
#       --record tests/fuzz_corpus/mcap/short_step.mcap
