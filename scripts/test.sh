#!/usr/bin/env bash
# Runs every test of the workspace. Installs first the Python packages the interop tests check
# our formats against (tests/requirements.txt: cantools), so it works on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1
python3 -m pip install --quiet --root-user-action=ignore -r tests/requirements.txt
cargo test --workspace --locked
