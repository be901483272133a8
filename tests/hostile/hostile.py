#!/usr/bin/env python3
"""Hostile input against a delaylab binary, tallied.

  tests/hostile/hostile.py --delaylab build/bin/delaylab [--mutants 3000] [--seed 16]
                           [--workers 2] [--json report.json] [--fail-on-bad] [--quick]

Runs a list of cases against the binary: malformed and non-text files, bad
--set values on every kind of parameter, hostile command-line arguments,
damaged result stores given to `merge` and `--resume` (real stores edited
with sqlite3), misbehaving plugins (with --test-plugins, the build's
test-plugins folder: throws of an int, a C string or a std::exception from
a constructor, restart or update), and
`--mutants` experiment files made by mutating the suite's (experiments/) at
random (seeded, so a run is repeatable). Each case runs `validate` and then
`run --out <scratch>` in a scratch folder, under a time limit and a 4 GB
address-space limit (so that an unbounded allocation fails instead of
swapping the machine; with --sanitized, for an ASan build whose shadow memory
needs more address space than that, ASan's own 4 GB resident-memory limit
instead, and six times the time limit), and is classified by the worse of its two outcomes:

  ran            exit 0, 1 or 3, as a mutant may (a valid file, a failed run or claim)
  clear error    exit 2, one message naming the file (or the --set or flag at fault)
  crash          killed by a signal, exit 1 with "internal error", or a sanitizer's report
  hang           past the time limit
  partial output refused (exit 2), but files were written
  wrong exit     validate and run disagree, an exit code outside 0-3, exit 2 without a
                 message that names the file, --set or flag, or a must-refuse case accepted
  lost file      a file that was not delaylab's (planted in or beside the output folder)
                 changed or gone, or something written through a planted link

Cases with a `setup` prepare the scratch first: a user's files in the output
folder (foreign folder), a symbolic link planted as the lock file or the
staging folder (symlink lock), a working folder deleted before the command
starts (deleted cwd, which must end at once, not spin).

--fail-on-bad exits 1 when any case is a crash, hang, partial output or wrong
exit (the ctest entry `hostile: ...` uses it, --quick, with 150 mutants).
Needs only Python 3's standard library.
"""
import argparse
import concurrent.futures
import json
import os
import pathlib
import random
import re
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent
SUITE = sorted((REPO / "experiments").rglob("*.toml"))
# The time limits' factor for a sanitized build (--sanitized). Under ASan the
# trade-off study's validate takes 95 s alone and 120 s or more with the test's
# two workers on a busier machine (CI on 2026-12-24 called two of its mutants
# hangs at a factor of 6): 10 leaves it room, and a real hang never ends.
SANITIZED_SLOWDOWN = 10
GOOD = REPO / "tests" / "integration" / "experiments" / "good.toml"

BAD = ("crash", "hang", "partial output", "wrong exit", "lost file")
ORDER = ("ran", "clear error") + BAD

# Values a mutation or a --set puts where a value was.
HOSTILE_VALUES = [
    "0", "-1", "1", "2", "3.0", "0.5", "-0.0", "1e9", "1e10", "1e308", "-1e308", "1e-320",
    "4294967296", "2147483648", "9223372036854775807", "-9223372036854775808", "922337203685477581",
    "inf", "-inf", "nan", "+inf", '"x"', '""', "true", "false", "[]", "[1, 2]", "[inf]", "[nan, 1]",
    "[[1.0], [2.0]]", '["a"]', "{}", "{ linspace = [0, 1, 1000000] }", "{ logspace = [300, 400, 3] }",
    "10000001", "300", "301",
]


def call(binary, args, cwd, timeout, deleted_cwd=False):
    """(exit code or -signal or None for a hang, stderr). With deleted_cwd, the
    command starts in a fresh folder below `cwd` that is removed first."""
    env = {k: v for k, v in os.environ.items() if k != "DELAYLAB_PLUGIN_PATH"}
    env["CI"] = "1"
    argv = [binary] + args
    if deleted_cwd:
        gone = pathlib.Path(tempfile.mkdtemp(prefix="gone-", dir=cwd))
        argv = ["/bin/sh", "-c", 'd=$1; shift; cd "$d" && rmdir "$d" && exec "$@"', "sh", str(gone)] + argv
    try:
        p = subprocess.Popen(argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, env=env, start_new_session=True)
    except OSError as e:
        return 127, str(e)
    try:
        _, err = p.communicate(timeout=timeout)
        return p.returncode, err.decode("utf-8", "replace")
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        return None, ""


def clear(err, names):
    """One error message that names one of `names` (the file, a --set, a flag)."""
    lines = [l for l in err.splitlines() if l.strip() and not l.startswith("delaylab: warning:")]
    if not lines:
        return False
    text = "\n".join(lines)
    if "internal error" in text:
        return False
    return any(n and n in text for n in names)


# what ASan, UBSan and LeakSanitizer print when they find something (their
# exit code is 1 by default, which a mutant may also exit with)
SANITIZER_REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:")


def outcome(code, err, names):
    if code is None:
        return "hang"
    if code < 0 or any(s in err for s in SANITIZER_REPORTS):
        return "crash"
    if code == 1 and "internal error" in err:
        return "crash"
    if code in (0, 1, 3):
        return "ran"
    if code == 2:
        return "clear error" if clear(err, names) else "wrong exit"
    return "wrong exit"


def files_in(d):
    return [p for p in pathlib.Path(d).rglob("*") if not p.is_dir()]


def snapshot(paths):
    """What each planted path is now: a link's target, a file's bytes, or None."""
    out = {}
    for p in paths:
        p = pathlib.Path(p)
        if p.is_symlink():
            out[str(p)] = ("link", os.readlink(p))
        elif p.is_file():
            out[str(p)] = ("file", p.read_bytes())
        else:
            out[str(p)] = None
    return out


def set_up(setup, work, out):
    """Plants what a `setup` case needs; returns the paths that must be as they were after it."""
    if setup == "foreign folder":
        (out / "data").mkdir(parents=True)
        (out / "summary.json").write_text("{}\n")
        (out / "measurements.csv").write_text("t,level\n")
        (out / "data" / "mine.txt").write_text("mine\n")
        return [out / "summary.json", out / "measurements.csv", out / "data" / "mine.txt"]
    if setup in ("symlink lock", "symlink staging"):
        victim = work / "victim.txt"
        victim.write_text("precious\n")
        planted = work / (".out.lock" if setup == "symlink lock" else ".out.partial")
        os.symlink(victim, planted)
        return [victim, planted]
    return []


def run_case(binary, case, timeout):
    """case: {id, file (path or text), args, refuse, names, setup}; returns the case with its outcome."""
    work = pathlib.Path(tempfile.mkdtemp(prefix="hostile-"))
    try:
        if "store" in case:
            return run_store_case(binary, case, work, timeout)
        if "text" in case:
            f = work / os.fsdecode(case.get("filename", b"experiment.toml"))
            f.write_bytes(case["text"])
        else:
            f = pathlib.Path(case["file"])
        fstr = str(f)
        out = work / "out"
        names = [fstr, "--set", "--jobs", "--max-runs", "--out", "--plugin-path", str(out)] + case.get("names", [])
        runs = work / "cwd"
        runs.mkdir()
        planted = set_up(case.get("setup"), work, out)
        before = snapshot(planted)
        deleted = case.get("setup") == "deleted cwd"
        v_code, v_err = (None, "")
        if case.get("validate", True):
            v_code, v_err = call(binary, ["validate", fstr] + case.get("vargs", case["args"]), runs, timeout, deleted)
            v = outcome(v_code, v_err, names)
        else:
            v = None
        out_arg = case.get("out", str(out))
        out_args = ["--out", out_arg] if out_arg else []  # "out": "" for the default out/NAME
        r_code, r_err = call(binary, ["run", fstr] + out_args + ["--quiet"] + case["args"], runs, timeout * 3, deleted)
        r = outcome(r_code, r_err, names)
        left = [p for p in files_in(out) + files_in(runs) if p not in planted]
        worst = r
        if r == "clear error" and left:
            worst = "partial output"
        if v is not None:
            if ORDER.index(v) > ORDER.index(worst):
                worst = v
            elif v == "ran" and v_code == 0 and r == "clear error":
                worst = "partial output" if left else "wrong exit"  # validate said ok, run refused
            elif v == "clear error" and r == "ran":
                worst = "wrong exit"  # validate refused what run ran
        if case.get("refuse") and worst == "ran":
            worst = "wrong exit"  # must be refused, was accepted
        if snapshot(planted) != before:
            worst = "lost file"
        case = dict(case)
        case.pop("text", None)
        case.pop("filename", None)
        case.update(outcome=worst, validate=[v_code, v_err[-400:]], run=[r_code, r_err[-400:]],
                    left=[str(p.relative_to(work)) for p in left[:5]])
        return case
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run_store_case(binary, case, work, timeout):
    """A damaged store given to `merge` or to `run --resume`: it must be refused (exit 2, naming the
    store, "damaged store" or "not a delaylab result store") with nothing written."""
    store = work / "store.sqlite"
    shutil.copyfile(case["store"], store)
    con = sqlite3.connect(store)
    con.executescript(case["sql"])
    con.commit()
    con.close()
    out = work / "out"
    if case["how"] == "merge":
        args = ["merge", str(out), str(store), case["other"], "--quiet"]
    else:
        (work / ".out.partial").mkdir()
        shutil.move(store, work / ".out.partial" / "results.sqlite")
        store = work / ".out.partial" / "results.sqlite"
        args = ["run", case["experiment"], "--out", str(out), "--resume", "--quiet"]
    code, err = call(binary, args, work, timeout * 3)
    worst = outcome(code, err, [str(store)])
    if worst == "clear error" and "damaged store" not in err and "not a delaylab result store" not in err:
        worst = "wrong exit"
    if worst == "ran":
        worst = "wrong exit"  # a damaged store must be refused
    left = files_in(out)
    if worst == "clear error" and left:
        worst = "partial output"
    case = {k: v for k, v in case.items() if k not in ("store", "other", "experiment")}
    case.update(outcome=worst, validate=[None, ""], run=[code, err[-400:]], left=[str(p) for p in left[:5]])
    return case


# Edits of a real store that delaylab cannot have written (sqlite3, as a user would).
STORE_DAMAGE = {
    "a cell index out of range": "UPDATE chunks SET partials = CAST(x'ff00000000000000' || substr(partials, 9) AS BLOB)",
    "extra per-run records": "UPDATE chunks SET records = CAST(records || substr(records, 1, 104) AS BLOB)",
    "records cut short": "UPDATE chunks SET records = CAST(substr(records, 1, 50) AS BLOB)",
    "records of another type": "UPDATE chunks SET records = 'text'",
    "a chunk beyond the plan": "UPDATE chunks SET chunk = chunk + 1000",
    "a negative chunk": "UPDATE chunks SET chunk = -chunk - 1",
    "meta replicates 0": "UPDATE meta SET value = '0' WHERE key = 'replicates'",
    "meta replicates changed": "UPDATE meta SET value = value + 7 WHERE key = 'replicates'",
    "meta replicates 2^63": "UPDATE meta SET value = '9223372036854775808' WHERE key = 'replicates'",
    "meta cells 0": "UPDATE meta SET value = '0' WHERE key = 'cells'",
    "meta chunk_runs 0": "UPDATE meta SET value = '0' WHERE key = 'chunk_runs'",
    "meta shard 3/2": "UPDATE meta SET value = '3/2' WHERE key = 'shard'",
    "meta shard 0/0": "UPDATE meta SET value = '0/0' WHERE key = 'shard'",
    "meta plugins not JSON": "UPDATE meta SET value = '[{' WHERE key = 'plugins'",
    "meta overrides a number": "UPDATE meta SET value = '7' WHERE key = 'overrides'",
    "meta without identity": "DELETE FROM meta WHERE key = 'identity'",
    "a chunk's first_run changed": "UPDATE chunks SET first_run = first_run + 3",
    "a chunk's runs changed": "UPDATE chunks SET runs = runs + 1",
    "a status that does not exist":
        "UPDATE chunks SET records = CAST(substr(records, 1, 8) || x'6300000000000000' || substr(records, 17) AS BLOB)",
    "a failed status without its failure":
        "UPDATE chunks SET records = CAST(substr(records, 1, 8) || x'0300000000000000' || substr(records, 17) AS BLOB)",
    "a failure of cell 2^40": "INSERT INTO failures SELECT 1099511627776, chunk, 1099511627776, 0, 0, 3, 0, 'y', 'p', 'm' "
                              "FROM chunks LIMIT 1",
    "a failure of a run that did not fail": "INSERT INTO failures SELECT first_run, chunk, 0, first_run, 0, 3, 0, 'y', 'p', 'm' "
                                           "FROM chunks LIMIT 1",
    "a trace claiming 2^56 values": "INSERT INTO traces SELECT 0, 0, chunk, '[\"t\"]', x'ffffffffffffff00ffffffffffffff00' "
                                    "FROM chunks ORDER BY chunk LIMIT 1",
    "a trace whose names are not JSON": "INSERT INTO traces SELECT 0, 0, chunk, '[', x'0000000000000000' FROM chunks "
                                        "ORDER BY chunk LIMIT 1",
    "the chunks table dropped": "DROP TABLE chunks",
    "the meta table emptied": "DELETE FROM meta",
}


def store_cases(binary, scratch, quick=False):
    """Shards and a whole grid of a small experiment, each store damaged in each way, merged and resumed."""
    exp = scratch / "store_grid.toml"
    exp.write_bytes(GOOD.read_bytes().replace(b"samples = 120", b"samples = 20000\nreplicates = 60")
                    + b'\n[grid]\n"plant.delay" = [1, 3]\n')
    made = {}
    for name, extra in [("s0", ["--shard", "0/2"]), ("s1", ["--shard", "1/2"]), ("whole", [])]:
        code, err = call(binary, ["run", str(exp), "--out", str(scratch / name), "--quiet"] + extra, scratch, 120)
        if code != 0:
            print(f"hostile: could not make the stores for the damaged-store cases: {err.strip()}", file=sys.stderr)
            return []
        made[name] = str(scratch / name / "results.sqlite")
    # the whole grid's store with a chunk left to run, as a killed run leaves it
    unfinished = scratch / "unfinished.sqlite"
    shutil.copyfile(made["whole"], unfinished)
    con = sqlite3.connect(unfinished)
    con.execute("DELETE FROM chunks WHERE chunk = 1")
    con.commit()
    con.close()
    cases = []
    damage = list(STORE_DAMAGE.items())[:8] if quick else list(STORE_DAMAGE.items())
    for what, sql in damage:
        cases.append({"id": f"store: merge, {what}", "store": made["s0"], "other": made["s1"], "sql": sql,
                      "how": "merge", "refuse": True})
        cases.append({"id": f"store: --resume, {what}", "store": str(unfinished), "experiment": str(exp), "sql": sql,
                      "how": "resume", "refuse": True})
    return cases


def plugin_cases(test_plugins):
    """A predictor that throws anything from anywhere: each run fails by name (exit 1), never the program."""
    cases = []
    for where in ["update", "restart", "constructor"]:
        for thrown in ["int", "text", "std"]:
            text = GOOD.read_bytes().replace(
                b'plugin = "smith"\nalpha = 1.0',
                b'plugin = "test_throw_any"\nin = "%s"\nthrown = "%s"\nbuilds_ok = 2' % (where.encode(), thrown.encode()))
            text = text.replace(b"samples = 120", b"samples = 120\nreplicates = 3") + b'\n[grid]\n"controller.kp" = [-1.36, -1.0]\n'
            cases.append({"id": f"plugin: throws {thrown} from {where}", "text": text, "refuse": False,
                          "args": ["--plugin-path", str(test_plugins), "--jobs", "1"],
                          "vargs": ["--plugin-path", str(test_plugins)],
                          "names": ["test_throw_any"]})
    return cases


# ---------------------------------------------------------------------------
# Hand-written cases

QUICK_VALUES = ["inf", "nan", "4294967296", "1e10", "-1", "[]", '"x"', "1e308", "9223372036854775807"]


def written_cases(scratch, quick=False, binary=None):
    cases = []
    good = str(GOOD)

    def add(id_, file=None, args=(), text=None, refuse=True, validate=True, vargs=None, names=(), setup=None,
            filename=None):
        c = {"id": id_, "args": list(args), "refuse": refuse, "validate": validate, "names": list(names)}
        if setup:
            c["setup"] = setup
        if filename:
            c["filename"] = filename
        if vargs is not None:
            c["vargs"] = list(vargs)
        if text is not None:
            c["text"] = text
        else:
            c["file"] = str(file)
        cases.append(c)

    # files that are not experiment files
    fifo = scratch / "fifo.toml"
    os.mkfifo(fifo)
    big = scratch / "big.toml"
    with open(big, "wb") as f:
        f.write(b"[experiment]\n")
        f.truncate(100_000_000)
    loop = scratch / "loop.toml"
    os.symlink(loop, loop)
    add("file: /dev/zero", "/dev/zero")
    add("file: /dev/null", "/dev/null")
    add("file: a FIFO", fifo)
    add("file: a folder", scratch)
    add("file: a binary", sys.executable)
    add("file: 100 MB", big)
    add("file: a symlink loop", loop)
    add("file: does not exist", scratch / "none.toml")
    add("file: empty", text=b"")
    add("file: a NUL byte", text=GOOD.read_bytes().replace(b"samples = 120", b"samples = 1\x0020"))
    add("file: invalid UTF-8", text=GOOD.read_bytes().replace(b"itest-good", b"itest-\xff\xfe"))
    add("file: a BOM only", text=b"\xef\xbb\xbf")
    add("file: 200 000 nested arrays", text=b"[experiment]\nx = " + b"[" * 200000 + b"]" * 200000 + b"\n")
    add("file: 100 000 keys", text=b"[experiment]\n" + b"".join(b"k%d = 1\n" % i for i in range(100000)))

    # --set on every kind of parameter, with hostile values
    paths = ["plant.delay", "plant.a", "plant.b", "plant.process_noise_variance", "plant.measurement_noise_variance",
             "plant.disturbance_gain", "predictor.alpha", "controller.kp", "controller.ti", "controller.u_max",
             "experiment.samples", "experiment.replicates", "experiment.seed", "metrics.start", "metrics.end",
             "metrics.offset_samples", "model.delay", "model.a", "model.gain_factor", "disturbance[0].at",
             "disturbance[0].size", "setpoint.initial"]
    never_valid = {"nan", "[nan, 1]", "[inf]", "{}", '["a"]'} | {"inf", "-inf", "+inf"}
    for p in paths:
        for v in QUICK_VALUES if quick else HOSTILE_VALUES:
            # most values are valid for some parameter: a case must be refused only when no
            # parameter takes its value (a NaN, an infinity where no limit is meant, a table)
            must = v in never_valid and not (p == "controller.u_max" and v in ("inf", "+inf"))
            add(f"--set {p}={v}", good, ["--set", f"{p}={v}"], refuse=must)
    for s in ["plant.delay", "=1", ".=1", "a.b.c.d=1", "disturbance[99999999999999999999].at=1",
              "disturbance[-1].at=1", "disturbance[1].at=1", "plant..delay=1", "plant.delay[0]=1",
              "experiment=1", "grid=1", "expect=1", "plot.x=1", "reduced=1", "plant.plugin=kfp",
              "predictor.plugin=arx", "predictor.plugin=\"\"", "x.y=1"]:
        add(f"--set {s}", good, ["--set", s])
    # command-line arguments
    # (validate takes neither, or not in every version: run alone)
    for j in ["-1", "257", "2147483648", "4294967296", "99999999999999999999", "abc", ""]:
        add(f"--jobs {j}", good, ["--jobs", j], validate=False)
    for m in ["0", "-5", "9223372036854775808", "abc", "1e3"]:
        add(f"--max-runs {m}", good, ["--max-runs", m], validate=False)
    add("--max-runs 1 on a grid", REPO / "experiments" / "walgama1989" / "fig04-variance-pi.toml", ["--max-runs", "1"],
        validate=False)
    add("--plugin-path /dev/zero", good, ["--plugin-path", "/dev/zero"], refuse=False, names=["/dev/zero"])
    add("--plugin-path a FIFO", good, ["--plugin-path", str(fifo)], refuse=False, names=[str(fifo)])
    add("an unknown option", good, ["--frobnicate"], names=["--frobnicate"])
    # the reproducers
    fig04 = REPO / "experiments" / "walgama1989" / "fig04-variance-pi.toml"
    add("issue: replicates 922337203685477581", fig04, ["--set", "experiment.replicates=922337203685477581"])
    add("issue: samples 10000000000", good, ["--set", "experiment.samples=10000000000"])
    add("issue: samples 1e9", good, ["--set", "experiment.samples=1e9"])
    add("issue: delay 4294967296", good, ["--set", "plant.delay=4294967296"])
    grid = GOOD.read_bytes() + b'\n[grid]\n"controller.kp" = { linspace = [-0.5, -1.5, 1000] }\n' \
                               b'"controller.ti" = { linspace = [5.0, 20.0, 1000] }\n'
    add("issue: a 1000 x 1000 grid", text=grid)
    labels = GOOD.read_bytes().replace(b'[predictor]\nplugin = "smith"\nalpha = 1.0\n', b"") + \
        b'\n[[grid.predictor]]\nlabel = "SP"\nplugin = "smith"\n[[grid.predictor]]\nlabel = "SP"\nplugin = "smith"\nalpha = 0.5\n'
    add("issue: two choices with one label", text=labels)
    for name, plot in [("unknown signal", b'signals = ["y", "nope"]'), ("replicate 99", b"replicate = 99"),
                       ("reversed range", b"range = [80, 20]"), ("infinite range", b"range = [0, inf]")]:
        add(f"issue: a timeseries plot with {name}",
            text=GOOD.read_bytes() + b'\n[[plot]]\nname = "p"\nkind = "timeseries"\n' + plot + b"\n")
    for name, text in [("kp = inf", b"kp = inf"), ("ti = nan", b"ti = nan")]:
        add(f"issue: {name}", text=GOOD.read_bytes().replace(b"kp = -1.36", text))
    add("issue: an infinite variance",
        text=GOOD.read_bytes().replace(b"measurement_noise_variance = 0.1", b"measurement_noise_variance = inf"))
    add("issue: a logspace that overflows",
        text=GOOD.read_bytes() + b'\n[grid]\n"predictor.alpha" = { logspace = [300, 400, 3] }\n')
    add("issue: value = nan", text=GOOD.read_bytes() + b'\n[[expect]]\nleft = { metric = "var_e" }\nop = "<"\nvalue = nan\n')
    add("issue: a negative tolerance",
        text=GOOD.read_bytes() + b'\n[[expect]]\nleft = { metric = "var_e" }\nop = "=="\nvalue = 0\ntolerance = -1\n')
    add("issue: a NaN set point", text=GOOD.read_bytes().replace(b"value = 1.0", b"value = nan"))
    # output folders (helper C's; in the tally all the same)
    f = scratch / "a-file"
    f.write_text("x")
    for o in [str(f), str(f / "below"), "/proc/delaylab-x"]:
        add(f"--out {o}", good, validate=False, names=[o])
        cases[-1]["out"] = o
    # issue 24: a user's files, links planted beside the output, a deleted working folder
    add("foreign folder: --out a folder of the user's files", good, validate=False, setup="foreign folder")
    add("symlink lock: .NAME.lock planted as a link", good, validate=False, setup="symlink lock")
    add("symlink lock: .NAME.partial planted as a link", good, validate=False, setup="symlink staging")
    for out in ["rel", ""]:
        add(f"deleted cwd: {'--out rel' if out else 'the default out/NAME'}", good, setup="deleted cwd",
            names=["the working folder no longer exists"])
        cases[-1]["out"] = out
    # issue 24: bytes that are not UTF-8, and a --set with content after its value
    add("non-UTF-8: an experiment file's name", text=GOOD.read_bytes(), filename=b"exp\xfe\xff.toml", refuse=False)
    add("non-UTF-8: an experiment file's name as its experiment's name",
        text=re.sub(rb"(?m)^name = .*\n", b"", GOOD.read_bytes()), filename=b"exp\xfe\xff.toml",
        names=["is not UTF-8 text"])
    # a plugin folder whose name is not UTF-8: the plugin guide's example, where this build keeps it
    example_so = pathlib.Path(binary or "").resolve().parent.parent / "tests" / "integration" / "plugin_cases" / \
        "smoothed" / "delaylab_smoothed.so"
    if binary and example_so.is_file():
        folder = scratch / os.fsdecode(b"plug\xff")
        folder.mkdir()
        shutil.copy(example_so, folder / example_so.name)
        add("non-UTF-8: a plugin folder's name", REPO / "docs" / "examples" / "smoothed" / "smoothed.toml",
            ["--plugin-path", str(folder)], refuse=False)
    for s in [b"experiment.description=caf\xe9", b"plant.delay\xff=3", b"experiment.name=\xc0\xaf"]:
        add(f"non-UTF-8: --set {s!r}", good, ["--set", os.fsdecode(s)])
    for s in ["controller.kp=-0.5\nti = 3.0", "controller.kp=-0.5\n[x]\ny = 1", "experiment.description=a\nb",
              "controller.kp=-0.5\rti = 3.0"]:
        add(f"trailing content: --set {s!r}", good, ["--set", s])
    return cases


# ---------------------------------------------------------------------------
# Mutants of the suite's files

NUMBER = re.compile(rb"(?<=[=\[,{ ])-?(?:\d[\d_]*\.?\d*(?:[eE][+-]?\d+)?|inf|nan)(?=[\s,\]}])")
KEY = re.compile(rb"^([A-Za-z_][A-Za-z0-9_]*)\s*=", re.M)
STRING = re.compile(rb'"[^"\n]*"')


def mutate(rng, text):
    ops = ["number", "number", "number", "delete", "duplicate", "swap", "truncate", "bytes", "key", "string",
           "append", "append"]
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        op = rng.choice(ops)
        lines = text.split(b"\n")
        if op == "number":
            spots = list(NUMBER.finditer(text))
            if spots:
                m = rng.choice(spots)
                text = text[:m.start()] + rng.choice(HOSTILE_VALUES).encode() + text[m.end():]
        elif op == "delete" and lines:
            del lines[rng.randrange(len(lines))]
            text = b"\n".join(lines)
        elif op == "duplicate" and lines:
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
            text = b"\n".join(lines)
        elif op == "swap" and len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            text = b"\n".join(lines)
        elif op == "truncate" and text:
            text = text[:rng.randrange(len(text))]
        elif op == "bytes":
            i = rng.randrange(len(text) + 1)
            text = text[:i] + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 8))) + text[i:]
        elif op == "key":
            keys = list(KEY.finditer(text))
            if keys:
                m = rng.choice(keys)
                k = m.group(1)
                k = k[:-1] if len(k) > 1 and rng.random() < 0.5 else k + b"x"
                text = text[:m.start(1)] + k + text[m.end(1):]
        elif op == "string":
            strings = list(STRING.finditer(text))
            if len(strings) > 1:
                a, b = rng.choice(strings), rng.choice(strings)
                text = text[:a.start()] + b.group(0) + text[a.end():]
        elif op == "append":
            text += rng.choice([
                b'\n[[plot]]\nname = "m"\nkind = "timeseries"\nreplicate = %d\n' % rng.choice([0, 1, 99, -1]),
                b'\n[[plot]]\nname = "m"\nkind = "metric_vs_param"\nmetric = "var_e"\nx = "predictor.alpha"\nlog_x = true\n',
                b'\n[[plot]]\nname = "m"\nkind = "heatmap"\nmetric = "iae"\nx = "a"\ny = "b"\n',
                b'\n[[plot]]\nname = "m"\nkind = "frequency_response"\npoints = %s\n' % rng.choice(HOSTILE_VALUES).encode(),
                b'\n[[expect]]\nleft = { metric = "var_e", reduce = "min" }\nop = "<"\nvalue = %s\n' % rng.choice(HOSTILE_VALUES).encode(),
                b'\n[grid]\n"controller.kp" = %s\n' % rng.choice(HOSTILE_VALUES).encode(),
                b'\n[grid.zip.z]\n"controller.kp" = [-1.0, -1.1]\n"controller.ti" = [10.0]\n',
                b'\n[reduced]\n"experiment.samples" = %s\n' % rng.choice(HOSTILE_VALUES).encode(),
                b'\n[[disturbance]]\nplugin = "step"\nat = %s\nsize = 1.0\n' % rng.choice(HOSTILE_VALUES).encode(),
            ])
    return text


def mutant_cases(n, seed):
    rng = random.Random(seed)
    sources = [(p, p.read_bytes()) for p in SUITE]
    cases = []
    for i in range(n):
        path, text = rng.choice(sources)
        cases.append({"id": f"mutant {i} of {path.name}", "text": mutate(rng, text), "args": ["--reduced"],
                      "vargs": ["--reduced"], "refuse": False, "validate": True})
    return cases


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--delaylab", required=True)
    ap.add_argument("--mutants", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds for validate (run: 3x)")
    ap.add_argument("--json")
    ap.add_argument("--only", help="only cases whose id contains this")
    ap.add_argument("--fail-on-bad", action="store_true")
    ap.add_argument("--quick", action="store_true", help="fewer --set values per parameter (for ctest)")
    ap.add_argument("--test-plugins", help="the build's test-plugins folder: add the misbehaving-plugin cases")
    ap.add_argument("--sanitized", action="store_true",
                    help="the binary is built with ASan: limit resident memory through ASan, not address space")
    a = ap.parse_args()
    binary = str(pathlib.Path(a.delaylab).resolve())
    # the children inherit it: an unbounded allocation fails instead of swapping the machine
    if a.sanitized:
        asan = os.environ.get("ASAN_OPTIONS", "")
        os.environ["ASAN_OPTIONS"] = (asan + ":" if asan else "") + "hard_rss_limit_mb=4096"
        # ASan and UBSan run our code 10-25 times slower: the exact analysis of the largest
        # study (tradeoff-on-the-batch, 1290 cells, 4 s in release) takes 95 s there, which a
        # release build's limit would call a hang
        a.timeout *= SANITIZED_SLOWDOWN
    else:
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    scratch = pathlib.Path(tempfile.mkdtemp(prefix="hostile-files-"))
    try:
        cases = written_cases(scratch, a.quick, binary) + store_cases(binary, scratch, a.quick) + mutant_cases(a.mutants, a.seed)
        if a.test_plugins:
            cases += plugin_cases(pathlib.Path(a.test_plugins).resolve())
        if a.only:
            cases = [c for c in cases if a.only in c["id"]]
        with concurrent.futures.ThreadPoolExecutor(a.workers) as pool:
            results = list(pool.map(lambda c: run_case(binary, c, a.timeout), cases))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    tally = {k: 0 for k in ORDER}
    for r in results:
        tally[r["outcome"]] += 1
    written = [r for r in results if not r["id"].startswith("mutant")]
    mutants = [r for r in results if r["id"].startswith("mutant")]
    print(f"{binary}: {len(results)} cases ({len(written)} written, {len(mutants)} mutants, seed {a.seed})")
    print("| cases | ran | clear errors | crashes | hangs | partial outputs | wrong exit codes | lost files |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| {len(results)} | " + " | ".join(str(tally[k]) for k in ORDER) + " |")
    bad = [r for r in results if r["outcome"] in BAD]
    for r in bad[:40]:
        print(f"  {r['outcome']}: {r['id']}: validate {r['validate'][0]}, run {r['run'][0]}: "
              f"{(r['run'][1] or r['validate'][1]).strip().splitlines()[-1:] if (r['run'][1] or r['validate'][1]).strip() else ''}"
              f"{' left ' + ', '.join(r['left']) if r['left'] else ''}")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps({"tally": tally, "cases": results}, indent=1))
    sys.exit(1 if a.fail_on_bad and bad else 0)


if __name__ == "__main__":
    main()
