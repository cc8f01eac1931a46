#!/usr/bin/env python3
"""Enforces the dependency rules of docs/ARCHITECTURE.md on the resolved Cargo graph.

- slam-core is pure: nothing in its normal dependency tree may be an I/O, async, GUI, image or CLI
  crate;
- arrows point down only: sim and explore do not depend on each other or on crawler-io; crawler-io
  does not depend on sim; no library crate depends on the app.

Run from the repository root: `python3 scripts/check_dependencies.py`. Exits non-zero on a breach.
"""
import json
import subprocess
import sys

FORBIDDEN_IN_CORE = {"tokio", "mcap", "egui", "eframe", "image", "clap", "serialport", "foxglove", "indicatif"}
FORBIDDEN_EDGES = {
    "slam-core": {"sim", "explore", "crawler-io", "viewer", "crawler-slam"},
    "sim": {"explore", "crawler-io", "viewer", "crawler-slam"},
    "explore": {"sim", "crawler-io", "viewer", "crawler-slam"},
    "crawler-io": {"sim", "explore", "viewer", "crawler-slam"},
    "viewer": {"crawler-slam"},
}


def main():
    meta = json.loads(
        subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--locked"], text=True)
    )
    names = {p["id"]: p["name"] for p in meta["packages"]}
    graph = {}
    for node in meta["resolve"]["nodes"]:
        normal = [
            d["pkg"]
            for d in node["deps"]
            if any(k["kind"] in (None, "normal") for k in d["dep_kinds"])
        ]
        graph[node["id"]] = normal

    def closure(start):
        seen, todo = set(), [start]
        while todo:
            for d in graph.get(todo.pop(), []):
                if d not in seen:
                    seen.add(d)
                    todo.append(d)
        return {names[i] for i in seen}

    ids = {names[i]: i for i in graph if names[i] in FORBIDDEN_EDGES}
    failures = []
    for crate, banned in FORBIDDEN_EDGES.items():
        if crate not in ids:
            continue
        deps = closure(ids[crate])
        for bad in sorted(deps & banned):
            failures.append(f"{crate} must not depend on {bad}")
        if crate == "slam-core":
            for bad in sorted(deps & FORBIDDEN_IN_CORE):
                failures.append(f"slam-core is pure but depends on {bad}")
    for f in failures:
        print("dependency rule broken:", f, file=sys.stderr)
    if not failures:
        print(f"dependency rules hold for {len(ids)} crates")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
