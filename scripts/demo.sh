#!/usr/bin/env bash
# `make demo`: runs the demo experiments with the freshly built CLI and writes
# the report under out/. Later suites add themselves to the list below.
set -euo pipefail
cd "$(dirname "$0")/.."
cli=build/bin/delaylab
experiments=(experiments/examples/smith-pi.toml)
for e in "${experiments[@]}"; do
  "$cli" run "$e"
done
echo "demo: outputs under out/"
