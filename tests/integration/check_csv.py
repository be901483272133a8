#!/usr/bin/env python3
"""Reads every *.csv under the given folders back with Python's csv module
and fails unless each has a header and every row has the header's number of
columns (RFC 4180: what cells.csv, the plot CSVs and the traces promise).

  check_csv.py [--run DELAYLAB EXPERIMENT OUT] [--expect-field TEXT]... DIR...

--run first runs `DELAYLAB run EXPERIMENT --out OUT -q` and adds OUT to the
folders; --expect-field requires some CSV to hold TEXT as one whole field
(a label or coordinate that needs quoting, read back intact)."""
import argparse
import csv
import pathlib
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--run", nargs=3, metavar=("DELAYLAB", "EXPERIMENT", "OUT"))
    ap.add_argument("--expect-field", action="append", default=[])
    ap.add_argument("dirs", nargs="*", type=pathlib.Path)
    a = ap.parse_args()
    dirs = list(a.dirs)
    if a.run:
        delaylab, experiment, out = a.run
        r = subprocess.run([delaylab, "run", experiment, "--out", out, "-q"])
        if r.returncode != 0:
            sys.exit(f"check_csv: delaylab run {experiment} exited {r.returncode}")
        dirs.append(pathlib.Path(out))
    files = sorted(f for d in dirs for f in d.rglob("*.csv"))
    if not files:
        sys.exit("check_csv: no CSV files under " + ", ".join(map(str, dirs)))
    bad, fields = [], set()
    for f in files:
        with open(f, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh, strict=True))
        if not rows or not rows[0]:
            bad.append(f"{f}: no header")
            continue
        width = len(rows[0])
        for i, row in enumerate(rows[1:], start=2):
            if len(row) != width:
                bad.append(f"{f}:{i}: {len(row)} fields, the header has {width}")
                break
        for row in rows[:50]:
            fields.update(row)
    for text in a.expect_field:
        if text not in fields:
            bad.append(f"no CSV holds the field {text!r}")
    for b in bad:
        print("check_csv:", b, file=sys.stderr)
    print(f"check_csv: {len(files)} CSV file(s), {len(bad)} problem(s)")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
