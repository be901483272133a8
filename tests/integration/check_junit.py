#!/usr/bin/env python3
"""Reads a JUnit XML file with a real XML parser and checks the structure of
the common JUnit schema: testsuites / testsuite(name, tests, failures,
errors, skipped, time) / testcase(name, classname, time) / failure | error |
skipped, with each count equal to the test cases it counts. Prints the
cases as JSON (for ci_test.cpp) and exits 1 naming the first problem."""
import json
import sys
import xml.etree.ElementTree as ET


def fail(why):
    print(f"check_junit: {sys.argv[1]}: {why}", file=sys.stderr)
    sys.exit(1)


def number(el, attr, kind):
    if attr not in el.attrib:
        fail(f"<{el.tag}> has no '{attr}' attribute")
    try:
        v = kind(el.attrib[attr])
    except ValueError:
        fail(f"<{el.tag} {attr}=\"{el.attrib[attr]}\"> is not a number")
    if v < 0:
        fail(f"<{el.tag} {attr}> is negative")
    return v


root = ET.parse(sys.argv[1]).getroot()
if root.tag != "testsuites":
    fail(f"the root is <{root.tag}>, not <testsuites>")
out = {"name": root.attrib.get("name"), "suites": []}
totals = dict(tests=0, failures=0, errors=0, skipped=0)
for suite in root:
    if suite.tag != "testsuite":
        fail(f"<testsuites> holds <{suite.tag}>")
    if not suite.attrib.get("name"):
        fail("a <testsuite> without a name")
    counts = {k: number(suite, k, int) for k in totals}
    number(suite, "time", float)
    cases = []
    for case in suite:
        if case.tag in ("properties", "system-out", "system-err"):
            continue
        if case.tag != "testcase":
            fail(f"<testsuite> holds <{case.tag}>")
        for a in ("name", "classname"):
            if not case.attrib.get(a):
                fail(f"a <testcase> without '{a}'")
        number(case, "time", float)
        results = [c for c in case if c.tag in ("failure", "error", "skipped")]
        if len(results) > 1:
            fail(f"testcase {case.attrib['name']} has {len(results)} results")
        r = results[0] if results else None
        if r is not None and r.tag in ("failure", "error") and "message" not in r.attrib:
            fail(f"the <{r.tag}> of {case.attrib['name']} has no message")
        out_text = "".join(c.text or "" for c in case if c.tag == "system-out")
        cases.append({"name": case.attrib["name"], "classname": case.attrib["classname"],
                      "result": r.tag if r is not None else "pass",
                      "message": r.attrib.get("message", "") if r is not None else "",
                      "text": ((r.text or "") if r is not None else "") + out_text})
    seen = dict(tests=len(cases), failures=sum(c["result"] == "failure" for c in cases),
                errors=sum(c["result"] == "error" for c in cases),
                skipped=sum(c["result"] == "skipped" for c in cases))
    if seen != counts:
        fail(f"testsuite {suite.attrib['name']} says {counts}, its test cases are {seen}")
    for k in totals:
        totals[k] += counts[k]
    out["suites"].append({"name": suite.attrib["name"], "cases": cases})
for k in totals:
    if number(root, k, int) != totals[k]:
        fail(f"<testsuites {k}> is {root.attrib[k]}, its suites add up to {totals[k]}")
print(json.dumps(out))
