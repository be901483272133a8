#!/usr/bin/env bash
# `make demo`: regenerates the paper's figures (experiments/walgama1989) into
# out/walgama1989/index.html, then runs the examples into out/<name>/.
set -euo pipefail
cd "$(dirname "$0")/.."
cli=build/bin/delaylab
status=0
start=$(date +%s%N)
"$cli" suite experiments/walgama1989 --out out/walgama1989 || status=$?
end=$(date +%s%N)
for e in experiments/examples/*.toml; do
  "$cli" run "$e" -q || status=$?
done
echo "demo: the paper's suite took $(( (end - start) / 1000000 )) ms; report: out/walgama1989/index.html; examples under out/"
exit $status
