#!/usr/bin/env bash
# Fails when an ELF file under the given folders has a RUNPATH or RPATH entry
# that is not $ORIGIN-based. The dynamic linker reads an empty entry as the
# working folder and a relative one against it, so a library of the right
# name placed there would run inside delaylab.
# Usage: check_runpaths.sh [--install BUILD_DIR PREFIX] DIR...
#   --install  first install BUILD_DIR into PREFIX (wiped), then check DIR...
#              (relative DIRs are taken under PREFIX)
set -euo pipefail

if [[ ${1:-} == --install ]]; then
  [[ $# -ge 4 ]] || { echo "usage: $0 [--install BUILD_DIR PREFIX] DIR..." >&2; exit 2; }
  build=$2 prefix=$3
  shift 3
  rm -rf "$prefix"
  cmake --install "$build" --prefix "$prefix" >/dev/null
  cd "$prefix"
fi
[[ $# -ge 1 ]] || { echo "usage: $0 [--install BUILD_DIR PREFIX] DIR..." >&2; exit 2; }

checked=0 bad=0
while IFS= read -r -d '' file; do
  [[ $(head -c 4 "$file" | od -An -c | tr -d ' ') == '177ELF' ]] || continue
  checked=$((checked + 1))
  # "0x... (RUNPATH)  Library runpath: [a:b:]" -> one entry a line, empty ones kept
  while IFS= read -r entry; do
    if [[ ! $entry =~ ^\$(ORIGIN|\{ORIGIN\})(/|$) ]]; then
      echo "$file: RUNPATH/RPATH entry '${entry}' is not \$ORIGIN-based" \
        "(full: $(readelf -d "$file" | grep -E '\((RUNPATH|RPATH)\)' | sed 's/.*: //'))"
      bad=$((bad + 1))
    fi
  done < <(readelf -d "$file" | sed -n 's/.*(\(RUNPATH\|RPATH\)).*\[\(.*\)\]$/\2/p' | awk -F: '{ for (i = 1; i <= NF; ++i) print $i }')
done < <(find "$@" -type f -print0)

if [[ $checked -eq 0 ]]; then
  echo "no ELF files under $*: nothing was checked" >&2
  exit 1
fi
echo "$checked ELF files checked under $*, $bad bad RUNPATH entries"
[[ $bad -eq 0 ]]
