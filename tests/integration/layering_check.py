#!/usr/bin/env python3
"""The host's layering (docs/architecture.md, "Where each part lives"), checked.

The build already refuses most wrong includes: each room of core/src/host is
an object library whose include folder only the rooms that declare it with
USES (core/src/host/CMakeLists.txt) can see. This test refuses the rest and
keeps the declarations honest:

  1. every host file lives in a room, and the rooms are the ones declared;
  2. a host file includes our headers by name alone ("exact.hpp"): a folder
     in the name ("../grid/runner.hpp") would reach past the declarations;
  3. each name it includes is in its own room or one it may use (the USES
     closure, as CMake propagates it), so the error names the rule, not just
     a missing file;
  4. the rules the architecture states hold in the declarations themselves:
     one USES too many in CMakeLists.txt fails here, with the rule it breaks;
  5. core (the host and the plugin API) never includes the reports;
  6. docs/architecture.md's tree names exactly the rooms there are.

Usage: layering_check.py SOURCE_DIR
"""
import pathlib
import re
import sys

# The architecture's rules: a room never depends on these, directly or not.
FORBIDDEN = {
    "support": ({"loading", "experiment", "loop", "analysis", "grid", "claims", "output", "tune"},
                "support is the ground floor: it uses no other room"),
    "loading": ({"experiment", "loop", "analysis", "grid", "claims", "output", "tune"},
                "loading a plugin needs no experiment"),
    "experiment": ({"loop", "analysis", "grid", "claims", "output", "tune"},
                   "reading an experiment never depends on running or analysing one"),
    "loop": ({"analysis", "grid", "claims", "output", "tune"},
             "one run of the loop knows nothing of grids, analyses or outputs"),
    "analysis": ({"loop", "grid", "claims", "output", "tune"},
                 "the exact analysis never depends on the loop engine's run or the result store"),
    "grid": ({"claims", "output", "tune"}, "running a grid never depends on the claims or the outputs"),
    "claims": ({"output", "tune"}, "claims are checked on results, not on the files written"),
    "output": ({"claims", "tune"}, "the outputs write what they are given; the claims are the caller's"),
    "tune": ({"output"}, "a search evaluates cells; what it found is written by its command"),
}

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def rooms_declared(cmake_file):
    """{room: set of rooms it USES} from the delaylab_room() calls."""
    text = cmake_file.read_text()
    rooms = {}
    for m in re.finditer(r"^delaylab_room\(([^)]*)\)", text, re.M):
        words = m.group(1).split()
        name, uses, mode = words[0], set(), None
        for w in words[1:]:
            if w in ("USES", "PRIVATE"):
                mode = w
            elif mode == "USES":
                uses.add(w)
        rooms[name] = uses
    return rooms


def closure(rooms, name):
    seen, todo = set(), list(rooms.get(name, ()))
    while todo:
        r = todo.pop()
        if r not in seen:
            seen.add(r)
            todo.extend(rooms.get(r, ()))
    return seen


def main():
    src = pathlib.Path(sys.argv[1])
    host = src / "core/src/host"
    rooms = rooms_declared(host / "CMakeLists.txt")
    problems = []

    if set(rooms) != set(FORBIDDEN):
        problems.append(f"core/src/host/CMakeLists.txt declares the rooms {sorted(rooms)}; this test knows "
                        f"{sorted(FORBIDDEN)}: a new room needs its rules here and in docs/architecture.md")
    for name in sorted(rooms):
        for bad in sorted(closure(rooms, name) & FORBIDDEN.get(name, (set(), ""))[0]):
            problems.append(f"core/src/host/CMakeLists.txt: room '{name}' reaches '{bad}' through USES, "
                            f"against the rule: {FORBIDDEN[name][1]}")

    for path in sorted(host.iterdir()):
        if path.is_file() and path.name != "CMakeLists.txt":
            problems.append(f"{path.relative_to(src)}: every host file lives in a room (a folder of core/src/host)")
        elif path.is_dir() and path.name not in rooms:
            problems.append(f"{path.relative_to(src)}/: a folder that core/src/host/CMakeLists.txt declares no room for")

    headers = {name: {p.name for p in (host / name).glob("*.hpp")} for name in rooms}
    owner = {h: name for name, hs in headers.items() for h in hs}
    api = {p.name for p in (src / "core/include/delaylab").glob("*.hpp")}

    for name in sorted(rooms):
        allowed = {name} | closure(rooms, name)
        for path in sorted((host / name).glob("*.[ch]pp")):
            for line_no, line in enumerate(path.read_text().splitlines(), 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                where = f"{path.relative_to(src)}:{line_no}"
                quote, target = m.groups()
                if quote == "<":
                    if target.startswith("delaylab/") and target[len("delaylab/"):] not in api:
                        problems.append(f"{where}: <{target}> is not a header of the plugin API "
                                        "(core/include/delaylab): core never includes the reports")
                    continue
                if "/" in target:
                    problems.append(f'{where}: "{target}": include a host header by its name alone, so that '
                                    "the rooms' declared dependencies decide what it may reach")
                    continue
                if target not in owner:
                    problems.append(f'{where}: "{target}" is no header of any room')
                elif owner[target] not in allowed:
                    rule = FORBIDDEN[name][1] if owner[target] in FORBIDDEN[name][0] else \
                        f"room '{name}' does not declare USES {owner[target]}"
                    problems.append(f'{where}: room \'{name}\' includes "{target}" of room '
                                    f"'{owner[target]}': {rule}")

    for path in sorted((src / "core/include/delaylab").glob("*.hpp")) + sorted((src / "core/src/api").glob("*")):
        for line_no, line in enumerate(path.read_text().splitlines(), 1):
            m = INCLUDE.match(line)
            if m and m.group(1) == '"':
                problems.append(f"{path.relative_to(src)}:{line_no}: the plugin API includes only "
                                f"<delaylab/…> headers and libraries, not \"{m.group(2)}\"")

    tree = (src / "docs/architecture.md").read_text()
    tree = tree[tree.index("core/src/host/"):]
    tree = tree[:tree.index("core/cli/")]
    listed = set(re.findall(r"^  ([a-z_]+)/ ", tree, re.M))
    if listed != set(rooms):
        problems.append(f"docs/architecture.md, \"Where each part lives\": the tree lists the rooms {sorted(listed)}, "
                        f"core/src/host has {sorted(rooms)}")

    for p in problems:
        print(p)
    files = sum(1 for name in rooms for _ in (host / name).glob("*.[ch]pp"))
    print(f"layering: {len(rooms)} rooms, {files} files, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
