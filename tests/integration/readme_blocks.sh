#!/usr/bin/env bash
# The README's code blocks, run as a reader would, in a scratch folder: each
# block is announced by a marker comment, <!-- readme-test: WHAT -->, which
# says what this test does with it; a block without one fails the test.
#
#   tour, overrides, plugins, grid, analyze   run with bash in the scratch folder (build/ there is the build
#                                             under test, experiments/ a copy); then what the text around
#                                             the block promises is checked
#   error of PATH=KEY        the block is the exact message `validate` prints for smith-pi.toml with KEY
#                            written for the key of PATH
#   part of FILE             the block is part of FILE, verbatim
#   file NAME                the block is written to NAME in the out-of-tree plugin's folder
#   out of tree              "# 1." lines run in the source folder, "# 2." lines in the plugin's folder,
#                            with HOME in the scratch folder (the block installs into $HOME/delaylab)
#   setup                    not run: it is what this test runs in
#   not run: WHY             not a command (a listing)
#
# Usage: readme_blocks.sh SOURCE_DIR BINARY_DIR SCRATCH_DIR
set -euo pipefail
root=$(cd "$1" && pwd)
bin_dir=$(cd "$2" && pwd)
scratch=$(realpath -m "$3")
case "$scratch/" in "$root"/build*/* | /tmp/*) ;; *) echo "refusing to use $scratch as a scratch folder" >&2; exit 2 ;; esac
rm -rf "$scratch"
mkdir -p "$scratch/blocks" "$scratch/work" "$scratch/my_plugins" "$scratch/home"
work=$scratch/work
ln -s "$bin_dir" "$work/build"
cp -r "$root/experiments" "$work/experiments"
unset DELAYLAB_PLUGIN_PATH CMAKE_PREFIX_PATH delaylab_DIR || true

fail() { printf 'FAIL: %s\n' "$*" >&2; exit 1; }
step() { printf '\n== %s\n' "$*"; }
contains() {  # contains FILE TEXT
  grep -qF -- "$2" "$1" || { echo "--- $1"; cat "$1"; fail "'$2' not found in $1"; }
}
# run_block N [DIR]: runs block N with bash -e in DIR (default the scratch work folder)
run_block() {
  local n=$1 dir=${2:-$work} rc=0
  (cd "$dir" && bash -euo pipefail "$scratch/blocks/$n.txt") >"$scratch/out.$n" 2>"$scratch/err.$n" || rc=$?
  if [[ $rc -ne 0 ]]; then
    echo "--- block"; cat "$scratch/blocks/$n.txt"; echo "--- stdout"; cat "$scratch/out.$n"; echo "--- stderr"; cat "$scratch/err.$n"
    fail "README block $n ($(sed -n "${n}p" "$scratch/manifest" | cut -f2)) exited $rc"
  fi
}
# promised_lines BLOCK OUTPUT: each "# -> TEXT" line of a block is a line the block printed (OUTPUT holds
# its stdout and stderr), "…" standing for text that varies (times, thread counts)
promised_lines() {
  local text line piece rest ok
  while IFS= read -r text; do
    ok=0
    while IFS= read -r line; do
      rest=$line ok=1
      while IFS= read -r piece; do
        [[ -z $piece ]] && continue
        [[ $rest == *"$piece"* ]] || { ok=0; break; }
        rest=${rest#*"$piece"}
      done <<< "${text//…/$'\n'}"
      (( ok )) && break
    done < "$2"
    (( ok )) || { echo "--- $2"; cat "$2"; fail "the README promises the line '$text', which was not printed"; }
  done < <(sed -n 's/^# -> //p' "$1")
}
json_has() {  # json_has FILE TEXT: a line of the pretty-printed JSON
  contains "$1" "$2"
}

# Split the README into blocks: blocks/N.txt, and manifest lines "N<TAB>marker<TAB>language".
awk -v dir="$scratch/blocks" '
  /^<!-- readme-test: .* -->$/ { marker = $0; sub(/^<!-- readme-test: /, "", marker); sub(/ -->$/, "", marker); next }
  /^```/ && !inside {
    n++; inside = 1; lang = substr($0, 4)
    if (marker == "") { printf "FAIL: README.md line %d: a code block without a <!-- readme-test: … --> marker\n", NR > "/dev/stderr"; bad = 1 }
    printf "%d\t%s\t%s\n", n, marker, lang > (dir "/../manifest"); marker = ""; printf "" > (dir "/" n ".txt"); next }
  /^```/ && inside { inside = 0; next }
  inside { print >> (dir "/" n ".txt") }
  END { exit bad }' "$root/README.md"

plugin_block_seen=0
while IFS=$'\t' read -r n marker lang; do
  block=$scratch/blocks/$n.txt
  case $marker in
  setup* | "not run"*)
    step "block $n: not run ($marker)"
    ;;
  tour)
    step "block $n: the tour's first run"
    run_block "$n"
    d=$work/out/smith-pi
    for f in summary.json response.png index.html; do [[ -s $d/$f ]] || fail "the tour promises out/smith-pi/$f"; done
    # the columns the comment lists are the trace's header
    promised=$(sed -n 's|.*out/smith-pi/trace.csv (\(.*\) per sample).*|\1|p' "$block" | sed 's/, /,/g')
    [[ -n $promised ]] || fail "the tour's comment no longer lists trace.csv's columns"
    [[ $(head -1 "$d/trace.csv") == "$promised" ]] || fail "trace.csv has columns '$(head -1 "$d/trace.csv")', the README says '$promised'"
    contains "$d/index.html" '<img src="response.png"'
    ;;
  overrides)
    step "block $n: overrides"
    run_block "$n"
    json_has "$work/out/smith-filtered/summary.json" '"alpha": 0.5'
    json_has "$work/out/smith-filtered/summary.json" '"measurement_noise_variance": 0.0'
    json_has "$work/out/smith-pi-as-kfp/summary.json" '"plugin": "kfp"'
    contains "$scratch/out.$n" "smith-pi.toml: ok"
    ;;
  "error of "*)
    step "block $n: the error message, as validate prints it"
    spec=${marker#error of }          # predictor.alpha=alpah
    key=${spec%%=*}; key=${key#*.}    # alpha
    wrong=${spec#*=}                  # alpah
    sed "s/^$key = /$wrong = /" "$work/experiments/examples/smith-pi.toml" >"$work/experiments/x.toml"
    rc=0
    (cd "$work" && build/bin/delaylab validate experiments/x.toml) >/dev/null 2>"$scratch/err.$n" || rc=$?
    [[ $rc -eq 2 ]] || fail "validate of the mistake exited $rc, the README says 2"
    diff -u "$block" "$scratch/err.$n" || fail "the README's error message is not what validate prints"
    ;;
  plugins)
    step "block $n: plugins, describe, help"
    run_block "$n"
    contains "$scratch/out.$n" "smith"
    contains "$scratch/out.$n" "pid 1.0.0 (controller)"
    contains "$scratch/out.$n" "Exit codes: 0 ok"
    contains "$scratch/out.$n" "DELAYLAB_PLUGIN_PATH"
    contains "$scratch/out.$n" "PASS realization"
    ;;
  "part of "*)
    file=${marker#part of }
    step "block $n: part of $file"
    [[ -f $root/$file ]] || fail "the README shows part of $file, which does not exist"
    [[ $(cat "$root/$file") == *"$(cat "$block")"* ]] || fail "the README's block $n is not part of $file, verbatim"
    ;;
  grid)
    step "block $n: the grid"
    run_block "$n"
    d=$work/out/sp-vs-kfp-grid
    [[ -s $d/variance.png && -s $d/variance.csv ]] || fail "the grid promises out/sp-vs-kfp-grid/variance.png"
    contains "$scratch/out.$n" "3200 run(s)"
    contains "$scratch/out.$n" "PASS"
    contains "$scratch/err.$n" "80 cell(s) × 40 replicate(s)"
    cat "$scratch/out.$n" "$scratch/err.$n" > "$scratch/printed.$n"
    promised_lines "$scratch/blocks/$n.txt" "$scratch/printed.$n"
    # one line per model gain factor: the plot's data has the gain factor as a column
    [[ $(head -1 "$d/variance.csv") == series,x_axis,x,model.gain_factor,* ]] || fail "variance.csv: $(head -1 "$d/variance.csv")"
    ;;
  analyze)
    step "block $n: analyze"
    run_block "$n"
    for what in "G_F(1)" "Kalman gain L" "Riccati solution M" "multiplications/step" "spectral radius"; do
      contains "$scratch/out.$n" "$what"
    done
    ;;
  "file "*)
    name=${marker#file }
    step "block $n: $name"
    cp "$block" "$scratch/my_plugins/$name"
    ;;
  "out of tree")
    step "block $n: the out-of-tree plugin"
    plugin_block_seen=1
    [[ -f $scratch/my_plugins/my_predictor.cpp && -f $scratch/my_plugins/CMakeLists.txt ]] ||
      fail "the out-of-tree block comes before the files it builds"
    awk '/^# 1\./ { part = 1; next } /^# 2\./ { part = 2; next } part == 1' "$block" >"$scratch/blocks/$n.1.txt"
    awk '/^# 2\./ { part = 2; next } part == 2' "$block" >"$scratch/blocks/$n.2.txt"
    [[ -s $scratch/blocks/$n.1.txt && -s $scratch/blocks/$n.2.txt ]] ||
      fail "the out-of-tree block no longer says where each command runs (# 1. …, # 2. …)"
    # make install builds and installs the build under test: the preset that owns it
    case $bin_dir in
      "$root/build") preset=release ;;
      "$root/build-debug") preset=debug ;;
      "$root/build-asan") preset=asan ;;
      "$root/build-fuzz") preset=fuzz ;;
      "$root/build-tsan") preset=tsan ;;
      *) echo "SKIP: $bin_dir is no preset's build folder, so 'make install' would build another"; exit 77 ;;
    esac
    rc=0
    (cd "$root" && HOME=$scratch/home PRESET=$preset BUILD_DIR=$bin_dir bash -euo pipefail "$scratch/blocks/$n.1.txt") \
      >"$scratch/out.$n.1" 2>&1 || rc=$?
    [[ $rc -eq 0 ]] || { tail -40 "$scratch/out.$n.1"; fail "step 1 of the out-of-tree block exited $rc"; }
    [[ -x $scratch/home/delaylab/bin/delaylab ]] || fail "make install put no delaylab in \$HOME/delaylab/bin"
    [[ -f $scratch/home/delaylab/share/delaylab/examples/smith-pi.toml ]] || fail "make install put no examples in share/delaylab"
    [[ -f $scratch/home/delaylab/share/delaylab/docs/README.md ]] || fail "make install put no docs in share/delaylab"
    rc=0
    # with the compiler of the build under test, as its plugins must be (the clang presets)
    compiler=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$bin_dir/CMakeCache.txt")
    (cd "$scratch/my_plugins" && HOME=$scratch/home CXX=$compiler bash -euo pipefail "$scratch/blocks/$n.2.txt") \
      >"$scratch/out.$n.2" 2>&1 || rc=$?
    [[ $rc -eq 0 ]] || { tail -40 "$scratch/out.$n.2"; fail "step 2 of the out-of-tree block exited $rc"; }
    contains "$scratch/out.$n.2" "my_predictor 1.0.0 (predictor)"
    contains "$scratch/out.$n.2" "gain (number) = 1.0"
    # the installed delaylab lists its examples
    HOME=$scratch/home "$scratch/home/delaylab/bin/delaylab" examples >"$scratch/out.examples"
    contains "$scratch/out.examples" "$scratch/home/delaylab/share/delaylab/examples"
    ;;
  *)
    fail "README block $n: unknown marker '$marker'"
    ;;
  esac
done <"$scratch/manifest"
[[ $plugin_block_seen -eq 1 ]] || fail "the README has no out-of-tree plugin block"
echo
echo "README blocks: ok"
