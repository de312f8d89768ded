#!/usr/bin/env python3
"""Compare two ngrc output folders (`ngrc reproduce --out`, `ngrc run --out`).

    python3 scripts/compare_results.py OLD NEW [--tolerance REL]

The regression check of every change: run `ngrc reproduce --no-render` before
and after, then this, and explain every number that moves. For each file of
either folder it says whether it is byte-identical, missing on one side, or
different; for CSV files (same header and row count) and JSON files (same
structure) it names the column or key whose numbers moved most, with the
largest relative difference |new - old| / max(|old|, |new|) and where it is
(the CSV line, or the JSON path; report.json's claims by id). Text cells and
strings must be equal.

run.json (the command line, timings and thread count change from run to run)
and the writer's marker .ngrc-output are skipped, and the version line of
report.md ("ngrc 0.1.0 (456f3279b7f0)") is not compared, unless --all is given.
Other text files are compared line by line.

Exit status: 0 if every file is identical or every numeric difference is at
most --tolerance (default 0: any difference), 1 if not, 2 if a folder cannot
be read.
"""

import argparse
import csv
import io
import json
import math
import os
import re
import sys

SKIPPED = {"run.json", ".ngrc-output"}
# report.md names the version and git hash that wrote it ("ngrc 0.1.0
# (456f3279b7f0)"): run metadata, like run.json, unless --all.
VERSION_LINE = re.compile(r"ngrc [0-9][0-9A-Za-z.+-]* \((?:[0-9a-f]{7,40}|unknown)\)")


def relative_difference(a, b):
    """|a - b| / max(|a|, |b|); 0 for equal values (infinities and NaNs too),
    inf when only one side is finite or NaN."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def as_number(text):
    try:
        return float(text)
    except ValueError:
        return None


class Moved:
    """The numbers of one file that differ: the largest relative difference
    per group (a CSV column or a JSON key) and where it is."""

    def __init__(self):
        self.groups = {}  # group -> (relative difference, location, old, new)
        self.structural = []  # differences that are not numbers

    def number(self, group, location, old, new):
        rel = relative_difference(old, new)
        if rel == 0.0:
            return
        best = self.groups.get(group)
        if best is None or rel > best[0]:
            self.groups[group] = (rel, location, old, new)

    def largest(self):
        return max((g[0] for g in self.groups.values()), default=0.0)


def compare_csv(old_text, new_text, moved):
    old_rows = list(csv.reader(io.StringIO(old_text)))
    new_rows = list(csv.reader(io.StringIO(new_text)))
    if not old_rows or not new_rows or old_rows[0] != new_rows[0]:
        moved.structural.append("header differs")
        return
    header = old_rows[0]
    if len(old_rows) != len(new_rows):
        moved.structural.append(f"{len(old_rows) - 1} rows before, {len(new_rows) - 1} after")
        return
    for line, (a_row, b_row) in enumerate(zip(old_rows[1:], new_rows[1:]), start=2):
        if len(a_row) != len(b_row):
            moved.structural.append(f"line {line}: {len(a_row)} cells before, {len(b_row)} after")
            continue
        for col, (a, b) in enumerate(zip(a_row, b_row)):
            if a == b:
                continue
            name = header[col] if col < len(header) else f"column {col + 1}"
            x, y = as_number(a), as_number(b)
            if x is None or y is None:
                moved.structural.append(f"line {line}, {name}: '{a}' before, '{b}' after")
            else:
                moved.number(name, f"line {line}", x, y)


def claim_list(value):
    """A list of objects with distinct ids (report.json's claims)."""
    if not isinstance(value, list) or not all(isinstance(v, dict) and "id" in v for v in value):
        return False
    ids = [v["id"] for v in value]
    return all(isinstance(i, str) for i in ids) and len(set(ids)) == len(ids)


def compare_keyed(old, new, where_of, moved):
    """The entries of two mappings key by key; where_of(key) names one."""
    for key in sorted(set(old) | set(new)):
        where = where_of(key)
        if key not in old or key not in new:
            side = "before" if key in old else "after"
            moved.structural.append(f"{where}: only {side}")
        else:
            compare_json(old[key], new[key], where, moved)


def compare_json(old, new, path, moved):
    if isinstance(old, bool) or isinstance(new, bool) or old is None or new is None:
        if old != new:
            moved.structural.append(f"{path or '/'}: {old!r} before, {new!r} after")
        return
    if isinstance(old, (int, float)) and isinstance(new, (int, float)):
        # One group per key, list positions folded: fig7.rmse[3] and
        # fig7.rmse[5] are one group; report.json's claims keep their ids.
        group = re.sub(r"\[\d+\]", "[]", path) if path else "/"
        moved.number(group, path, float(old), float(new))
        return
    if isinstance(old, dict) and isinstance(new, dict):
        compare_keyed(old, new, lambda key: f"{path}.{key}" if path else key, moved)
        return
    if claim_list(old) and claim_list(new):
        # report.json's claims, matched by id whatever their order.
        compare_keyed({c["id"]: c for c in old}, {c["id"]: c for c in new},
                      lambda cid: f"{path}[{cid}]", moved)
        return
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            moved.structural.append(f"{path}: {len(old)} entries before, {len(new)} after")
            return
        for i, (a, b) in enumerate(zip(old, new)):
            compare_json(a, b, f"{path}[{i}]", moved)
        return
    if old != new:
        moved.structural.append(f"{path or '/'}: {old!r} before, {new!r} after")


def files_of(folder, include_all):
    found = set()
    for root, _, names in os.walk(folder):
        for name in names:
            rel = os.path.relpath(os.path.join(root, name), folder)
            if include_all or os.path.basename(rel) not in SKIPPED:
                found.add(rel)
    return found


def compare_text(old_text, new_text, moved):
    old_lines = old_text.splitlines()
    new_lines = new_text.splitlines()
    if len(old_lines) != len(new_lines):
        moved.structural.append(f"{len(old_lines)} lines before, {len(new_lines)} after")
    for line, (a, b) in enumerate(zip(old_lines, new_lines), start=1):
        if a != b:
            moved.structural.append(f"line {line}: '{a}' before, '{b}' after")


def compare_file(old_path, new_path, rel, include_all):
    """None if byte-identical (or, without --all, identical but for the
    version line), else a Moved."""
    with open(old_path, "rb") as f:
        old_bytes = f.read()
    with open(new_path, "rb") as f:
        new_bytes = f.read()
    if old_bytes == new_bytes:
        return None
    moved = Moved()
    try:
        old_text = old_bytes.decode("utf-8")
        new_text = new_bytes.decode("utf-8")
    except UnicodeDecodeError:
        moved.structural.append("differs (binary)")
        return moved
    if not include_all:
        old_text = VERSION_LINE.sub("ngrc VERSION (HASH)", old_text)
        new_text = VERSION_LINE.sub("ngrc VERSION (HASH)", new_text)
        if old_text == new_text:
            return None
    if rel.endswith(".csv"):
        compare_csv(old_text, new_text, moved)
    elif rel.endswith(".json"):
        try:
            compare_json(json.loads(old_text), json.loads(new_text), "", moved)
        except json.JSONDecodeError as e:
            moved.structural.append(f"not JSON: {e}")
    else:
        compare_text(old_text, new_text, moved)
    return moved


def main(argv):
    parser = argparse.ArgumentParser(
        description="Compare two ngrc output folders file by file and number by number.")
    parser.add_argument("old", help="the folder before the change")
    parser.add_argument("new", help="the folder after the change")
    parser.add_argument("--tolerance", type=float, default=0.0,
                        help="the largest relative difference accepted (default 0)")
    parser.add_argument("--all", action="store_true",
                        help="compare run.json, .ngrc-output and report.md's version line too")
    args = parser.parse_args(argv)
    if not (args.tolerance >= 0.0 and math.isfinite(args.tolerance)):
        parser.error(f"--tolerance must be a finite number >= 0, got {args.tolerance}")
    for folder in (args.old, args.new):
        if not os.path.isdir(folder):
            print(f"compare_results: '{folder}' is not a folder", file=sys.stderr)
            return 2

    old_files = files_of(args.old, args.all)
    new_files = files_of(args.new, args.all)
    identical = 0
    failed = False
    for rel in sorted(old_files | new_files):
        if rel not in new_files or rel not in old_files:
            side = args.old if rel in old_files else args.new
            print(f"{rel}: only in {side}")
            failed = True
            continue
        moved = compare_file(os.path.join(args.old, rel), os.path.join(args.new, rel), rel,
                             args.all)
        if moved is None:
            identical += 1
            continue
        if not moved.structural and not moved.groups:
            # The same values, in another order (report.json's claims) or
            # another formatting: reported, not a failure.
            print(f"{rel}: differs in formatting or order only")
            continue
        beyond = bool(moved.structural) or moved.largest() > args.tolerance
        failed = failed or beyond
        verdict = "" if beyond else f" (within --tolerance {args.tolerance:g})"
        print(f"{rel}: differs{verdict}")
        for line in moved.structural[:10]:
            print(f"  {line}")
        if len(moved.structural) > 10:
            print(f"  ... and {len(moved.structural) - 10} more")
        for group, (rel_diff, where, old, new) in sorted(
                moved.groups.items(), key=lambda item: -item[1][0]):
            print(f"  {group}: max relative difference {rel_diff:.3g} at {where} "
                  f"({old!r} -> {new!r})")
    print(f"{identical} of {len(old_files | new_files)} files identical")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
