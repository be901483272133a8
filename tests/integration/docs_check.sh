#!/usr/bin/env bash
# The documentation stays true to the code (docs/README.md):
#   docs_check.sh generated CLI ROOT  docs/plugins.md and every generated block of docs/*.md
#                                     (<!-- generated: delaylab describe --docs NAME -->) are what
#                                     `delaylab describe` prints now (scripts/generate_docs.sh rewrites them)
#   docs_check.sh sources ROOT        a block marked <!-- source: FILE --> is FILE, verbatim
#   docs_check.sh links ROOT          every relative link of README.md and docs/*.md names a file,
#                                     and docs/README.md lists every page
#   docs_check.sh figures ROOT        every paragraph quoting a time in ns, µs or ms says it was measured or estimated
#   docs_check.sh references ROOT     no file cites a document outside the repository (a design note of the workshop)
set -euo pipefail
mode=$1
shift
fail() { printf 'FAIL: %s\n' "$*" >&2; exit 1; }

case $mode in
generated)
  cli=$1 root=$2
  unset DELAYLAB_PLUGIN_PATH || true
  regenerate="regenerate with 'scripts/generate_docs.sh build/bin/delaylab'"
  diff -u "$root/docs/plugins.md" <("$cli" describe --all --markdown) \
    || fail "docs/plugins.md is stale: $regenerate"
  # every block between <!-- generated: delaylab describe --docs NAME --> and <!-- end generated -->
  scratch=${TMPDIR:-/tmp}/delaylab-generated.$$
  trap 'rm -f "$scratch"' EXIT
  blocks=0
  for page in "$root"/docs/*.md; do
    while IFS= read -r name; do
      blocks=$((blocks + 1))
      awk -v marker="<!-- generated: delaylab describe --docs $name -->" '
        $0 == marker { inside = 1; next }
        inside && /^<!-- end generated -->$/ { exit }
        inside { print }' "$page" >"$scratch"
      diff -u "$scratch" <("$cli" describe --docs "$name") \
        || fail "$(basename "$page"): the generated table '$name' is stale: $regenerate"
    done < <(sed -n 's/^<!-- generated: delaylab describe --docs \([a-z-]*\) -->$/\1/p' "$page")
    [[ $(grep -c '^<!-- generated: ' "$page" || true) == $(grep -c '^<!-- end generated -->$' "$page" || true) ]] \
      || fail "$(basename "$page"): a <!-- generated: … --> marker without its <!-- end generated --> (or the reverse)"
  done
  # the tables the docs copy from the code, each generated where it is shown
  for expected in "experiment-file.md sections" "architecture.md plugin-kinds" "exact-analysis.md linearity" \
                  "command-line.md output-files"; do
    set -- $expected
    grep -qxF "<!-- generated: delaylab describe --docs $2 -->" "$root/docs/$1" \
      || fail "docs/$1 does not generate its table '$2' (<!-- generated: delaylab describe --docs $2 -->)"
  done
  [[ $blocks -gt 0 ]] || fail "no generated blocks found"
  ;;
sources)
  root=$1
  found=0
  for page in "$root"/docs/*.md; do
    while IFS= read -r file; do
      found=$((found + 1))
      [[ -f $root/$file ]] || fail "$page shows $file, which does not exist"
      block=$(awk -v marker="<!-- source: $file -->" '
        $0 == marker { want = 1; next }
        want == 1 && /^```/ { want = 2; next }
        want == 2 && /^```/ { exit }
        want == 2 { print }' "$page")
      [[ $block == "$(cat "$root/$file")" ]] || { diff -u "$root/$file" <(printf '%s\n' "$block") || true
        fail "$page shows a copy of $file that differs from it"; }
    done < <(sed -n 's/^<!-- source: \(.*\) -->$/\1/p' "$page")
  done
  [[ $found -gt 0 ]] || fail "no <!-- source: --> blocks found"
  ;;
links)
  root=$1
  for page in "$root"/README.md "$root"/docs/*.md; do
    dir=$(dirname "$page")
    # [text](target): relative targets only, without their #anchor
    while IFS= read -r target; do
      path=${target%%#*}
      [[ -z $path ]] && continue
      [[ -e $dir/$path ]] || fail "$page links to $target, which does not exist"
    done < <(grep -o '](\([^)]*\))' "$page" | sed 's/^](\(.*\))$/\1/' | grep -vE '^(https?:|mailto:)' || true)
  done
  for page in "$root"/docs/*.md; do
    name=$(basename "$page")
    [[ $name == README.md ]] && continue
    grep -qF "($name)" "$root/docs/README.md" || fail "docs/README.md does not list $name"
  done
  ;;
references)
  root=$1
  hits=$(grep -rnE 'DESIG[N](\.md| convention)|/work/shared|\.\./shared' "$root/README.md" "$root/docs" "$root/core" \
    "$root/plugins" "$root/reports" "$root/experiments" "$root/tests" "$root/cmake" "$root/scripts" \
    "$root/CMakeLists.txt" "$root/Makefile" --exclude=docs_check.sh || true)
  [[ -z $hits ]] || { printf '%s\n' "$hits"; fail "files cite documents outside the repository; cite docs/ instead"; }
  ;;
figures)
  # a measured time (a number of ns, µs or ms) is worthless without its conditions: every paragraph of
  # docs/*.md that quotes one says it was measured (and then on what, how and when) or that it is an
  # estimate; figures in seconds are not checked (too many are sample times). The README's Performance
  # section states its conditions once, at its top.
  root=$1
  for page in "$root"/docs/*.md; do
    bad=$(awk 'BEGIN { RS = "" } /^```/ { next } /[0-9] ?(ns|µs|ms)([^a-zA-Z]|$)/ && !/[Mm]easured|[Ee]stimate/ {
                 print substr($0, 1, 120) "…" }' "$page")
    [[ -z $bad ]] || fail "$(basename "$page") quotes a time without saying it was measured (when, on what) or estimated: $bad"
  done
  ;;
*)
  fail "unknown mode $mode"
  ;;
esac
echo "docs $mode: ok"
