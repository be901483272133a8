#!/usr/bin/env bash
# Regenerates what the docs copy from the code (docs/README.md): docs/plugins.md
# whole, and in every page each block between
#   <!-- generated: delaylab describe --docs NAME -->  and  <!-- end generated -->
# from `delaylab describe --docs NAME`. tests/integration/docs_check.sh
# (generated) fails while any of them is stale.
#   scripts/generate_docs.sh [DELAYLAB [ROOT]]     (default: build/bin/delaylab, the source tree)
set -euo pipefail
root=${2:-$(cd "$(dirname "$0")/.." && pwd)}
cli=${1:-$root/build/bin/delaylab}
[[ -x $cli ]] || { echo "generate_docs.sh: no delaylab at $cli (build it, or name it)" >&2; exit 2; }
unset DELAYLAB_PLUGIN_PATH || true  # the built-in plugins only

"$cli" describe --docs plugins >"$root/docs/plugins.md.new"
mv "$root/docs/plugins.md.new" "$root/docs/plugins.md"
for page in "$root"/docs/*.md; do
  grep -q '^<!-- generated: delaylab describe --docs ' "$page" || continue
  out=$page.new
  : >"$out"
  inside=0
  while IFS= read -r line || [[ -n $line ]]; do
    if [[ $inside == 1 ]]; then
      [[ $line == '<!-- end generated -->' ]] || continue
      inside=0
    fi
    printf '%s\n' "$line" >>"$out"
    if [[ $line =~ ^'<!-- generated: delaylab describe --docs '([a-z-]+)' -->'$ ]]; then
      "$cli" describe --docs "${BASH_REMATCH[1]}" >>"$out"
      inside=1
    fi
  done <"$page"
  [[ $inside == 0 ]] || { rm -f "$out"; echo "generate_docs.sh: $page: a generated block has no <!-- end generated -->" >&2; exit 1; }
  mv "$out" "$page"
done
echo "docs regenerated from $cli"
