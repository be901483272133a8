#!/usr/bin/env bash
# The out-of-tree plugin round trip (docs/plugin-guide.md):
#   1. install the build under test into a scratch prefix,
#   2. configure and build tests/integration/out_of_tree/ against it
#      (find_package(delaylab CONFIG REQUIRED) + delaylab_add_plugin),
#   3. run the INSTALLED delaylab with that plugin, via --plugin-path and via
#      DELAYLAB_PLUGIN_PATH: plugins, describe, validate, run.
# Usage: out_of_tree_roundtrip.sh BINARY_DIR SOURCE_DIR SCRATCH_DIR
#   BINARY_DIR  the delaylab build tree (fully built)
#   SOURCE_DIR  tests/integration of the source tree (read only)
#   SCRATCH_DIR a folder the script may wipe and fill (under the build tree)
set -euo pipefail

if [[ $# -ne 3 ]]; then
  echo "usage: $0 BINARY_DIR SOURCE_DIR SCRATCH_DIR" >&2
  exit 2
fi
bin_dir=$(cd "$1" && pwd)
src_dir=$(cd "$2" && pwd)
scratch=$(realpath -m "$3")
cmake=${CMAKE_COMMAND:-cmake}

case "$scratch/" in
  "$src_dir"/*) echo "refusing to write into the source tree: $scratch" >&2; exit 2 ;;
esac
rm -rf "$scratch"
mkdir -p "$scratch"
prefix=$scratch/prefix
plugin_build=$scratch/plugin-build
log=$scratch/log.txt

step() { printf '\n== %s\n' "$*"; }
fail() { printf 'FAIL: %s\n' "$*" >&2; exit 1; }
# run_expect CODE OUTFILE ERRFILE cmd...: runs cmd, fails unless it exits CODE
run_expect() {
  local want=$1 out=$2 err=$3; shift 3
  local rc=0
  "$@" >"$out" 2>"$err" || rc=$?
  if [[ $rc -ne $want ]]; then
    echo "--- stdout"; cat "$out"; echo "--- stderr"; cat "$err"
    fail "expected exit $want, got $rc: $*"
  fi
}
contains() {  # contains FILE TEXT
  grep -qF -- "$2" "$1" || { echo "--- $1"; cat "$1"; fail "'$2' not found in $1"; }
}

# A developer's own settings must not change the outcome.
unset DELAYLAB_PLUGIN_PATH CMAKE_PREFIX_PATH delaylab_DIR || true

step "install the build under test into $prefix"
"$cmake" --install "$bin_dir" --prefix "$prefix" >"$log" 2>&1 || { cat "$log"; fail "cmake --install"; }
installed=$prefix/bin/delaylab
[[ -x $installed ]] || fail "no installed delaylab at $installed"
config=$(find "$prefix" -name delaylabConfig.cmake -print -quit)
[[ -n $config ]] || fail "no delaylabConfig.cmake under $prefix"
echo "installed: $installed, package: $config"
if find "$prefix" -name 'delaylab_*.so' | grep -qE 'bad_|garbage|no_symbol|duplicate_name|throwing_parameters'; then
  fail "test plugins were installed: $(find "$prefix" -name 'delaylab_*.so')"
fi
if command -v ldd >/dev/null; then  # the installed CLI must not run on the build tree's libraries
  ldd "$installed" | grep -E 'libdelaylab_(core|plugin_api)' | grep -vqF "$prefix/" \
    && { ldd "$installed"; fail "the installed delaylab links libraries outside $prefix"; }
fi

step "configure and build the out-of-tree plugin against the installed package"
build_type=$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$bin_dir/CMakeCache.txt")
# the compiler the build under test used (delaylab loads only plugins built with it)
compiler=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$bin_dir/CMakeCache.txt")
"$cmake" -S "$src_dir/out_of_tree" -B "$plugin_build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_CXX_COMPILER="$compiler" \
  -DCMAKE_BUILD_TYPE="${build_type:-Release}" >"$log" 2>&1 || { cat "$log"; fail "configure the out-of-tree plugin"; }
grep -q "delaylab_DIR:PATH=$prefix/" "$plugin_build/CMakeCache.txt" \
  || fail "find_package(delaylab) did not pick the scratch prefix: $(grep delaylab_DIR "$plugin_build/CMakeCache.txt")"
"$cmake" --build "$plugin_build" >"$log" 2>&1 || { cat "$log"; fail "build the out-of-tree plugin"; }
lib=$plugin_build/delaylab_my_gain_predictor.so
[[ -f $lib ]] || { ls -la "$plugin_build"; fail "no plugin library at $lib"; }

# With another compiler than delaylab's, the plugin's configure says so (the
# CLI would refuse to load it) and names the compiler to use.
other=""
for c in clang++ g++; do
  p=$(command -v "$c" || true)
  if [[ -n $p ]] && ! "$p" --version | head -1 | cmp -s - <("$compiler" --version | head -1); then other=$p; break; fi
done
if [[ -n $other ]]; then
  step "configured with another compiler ($other), the plugin is refused at configure time"
  rc=0
  "$cmake" -S "$src_dir/out_of_tree" -B "$scratch/plugin-other" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_CXX_COMPILER="$other" >"$log" 2>&1 || rc=$?
  [[ $rc -ne 0 ]] || { cat "$log"; fail "configuring with $other succeeded"; }
  tr -s ' \n' ' ' <"$log" >"$log.flat"  # CMake wraps its messages
  contains "$log.flat" "delaylab refuses to load a plugin built with another compiler"
  contains "$log.flat" "-DCMAKE_CXX_COMPILER=$(command -v "$compiler")."  # a preset may name it without its folder
fi

work=$scratch/work  # the CLI's working folder: default outputs would land here, not in the source tree
mkdir -p "$work"
cd "$work"
o=$scratch/stdout.txt e=$scratch/stderr.txt

step "the installed delaylab uses the installed built-in plugins, not the build tree's"
run_expect 0 "$o" "$e" "$installed" plugins --json
contains "$o" "\"name\": \"smith\""
if grep -F "\"file\"" "$o" | grep -vqF "\"$prefix/"; then
  cat "$o"; fail "the installed delaylab loaded a plugin from outside $prefix"
fi
if grep -qF "my_gain" "$o"; then fail "my_gain is listed without its plugin path"; fi

step "without the plugin path, the experiment names the unknown plugin (exit 2)"
run_expect 2 "$o" "$e" "$installed" validate "$src_dir/out_of_tree/my_gain.toml"
contains "$e" "predictor.plugin: unknown predictor plugin 'my_gain'"

step "delaylab plugins --plugin-path lists it"
run_expect 0 "$o" "$e" "$installed" plugins --plugin-path "$plugin_build"
contains "$o" "my_gain"
contains "$o" "out-of-tree test predictor"
run_expect 0 "$o" "$e" "$installed" plugins --json --plugin-path "$plugin_build"
contains "$o" "\"file\": \"$lib\""

step "delaylab describe prints its parameters"
run_expect 0 "$o" "$e" "$installed" describe my_gain --plugin-path "$plugin_build"
contains "$o" "my_gain 0.3.0 (predictor)"
contains "$o" "gain (number) = 1"
contains "$o" "factor on the measured output"
contains "$o" "file: $lib"

step "validate, and a parameter of the plugin checked against its declaration"
run_expect 0 "$o" "$e" "$installed" validate "$src_dir/out_of_tree/my_gain.toml" --plugin-path "$plugin_build"
contains "$o" ": ok"
run_expect 2 "$o" "$e" "$installed" validate "$src_dir/out_of_tree/my_gain.toml" --plugin-path "$plugin_build" \
  --set predictor.gain=20
contains "$e" "--set predictor.gain=20: predictor.gain: "
contains "$e" "out of range"

check_outputs() {  # check_outputs DIR: trace.csv with yhat = 0.5 y on every row; summary.json names the plugin
  local dir=$1
  [[ -s $dir/trace.csv && -s $dir/summary.json ]] || { ls -la "$dir" || true; fail "missing outputs in $dir"; }
  contains "$dir/summary.json" "\"file\": \"$lib\""
  contains "$dir/summary.json" "\"gain\": 0.5"
  awk -F, -v file="$dir/trace.csv" '
    NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i
              if (!("y" in col) || !("yhat" in col)) { print file ": no y or yhat column"; exit 1 }
              next }
    { rows++; d = $col["yhat"] - 0.5 * $col["y"]; if (d < 0) d = -d
      if (d > 1e-9 * (1 + ($col["y"] < 0 ? -$col["y"] : $col["y"]))) { print file ": row " NR ": yhat != 0.5 y"; exit 1 } }
    END { if (rows != 60) { print file ": " rows " rows, expected 60"; exit 1 } }' "$dir/trace.csv" \
    || fail "the trace in $dir does not show the out-of-tree predictor's ŷ = gain · y"
  if find "$dir" -name '*.tmp*' | grep -q .; then fail "temporary files left in $dir"; fi
}

step "delaylab run --plugin-path"
run_expect 0 "$o" "$e" "$installed" run "$src_dir/out_of_tree/my_gain.toml" --plugin-path "$plugin_build" \
  --out "$scratch/out-flag" --quiet
check_outputs "$scratch/out-flag"

step "delaylab run with DELAYLAB_PLUGIN_PATH (a folder that does not exist first)"
run_expect 0 "$o" "$e" env DELAYLAB_PLUGIN_PATH="$scratch/no-such-folder:$plugin_build" \
  "$installed" run "$src_dir/out_of_tree/my_gain.toml" --out "$scratch/out-env" --quiet
check_outputs "$scratch/out-env"
cmp -s "$scratch/out-flag/trace.csv" "$scratch/out-env/trace.csv" || fail "the two runs differ"

step "the plugin path may name the library file itself"
run_expect 0 "$o" "$e" "$installed" describe my_gain --plugin-path "$lib"

step "the SDK's check-plugin test (delaylab_add_plugin(... CHECK)) passes, run by the installed delaylab"
ctest=$(dirname "$(command -v "$cmake")")/ctest
run_expect 0 "$o" "$e" "$ctest" --test-dir "$plugin_build" -V
contains "$o" "check-plugin: predictor 'my_gain'"
contains "$o" "PASS determinism"
contains "$o" "Test command: $installed"
run_expect 0 "$o" "$e" "$installed" check-plugin "$lib" --json
contains "$o" "\"passed\": true"

[[ -z $(ls -A "$work") ]] || { ls -la "$work"; fail "the CLI wrote into its working folder"; }
echo
echo "out-of-tree round trip: ok"
