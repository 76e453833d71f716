#!/usr/bin/env python3
"""Prints the criterion results under target/criterion as a table (median ns per call).

    cargo bench -p rmc-benches --bench dynamics && python3 benches/criterion_table.py [GROUP...]
"""
import json
import os
import sys

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "criterion")
rows = {}
cols = []
for group in sorted(os.listdir(root)):
    if group == "report" or (len(sys.argv) > 1 and group not in sys.argv[1:]):
        continue
    for bench in sorted(os.listdir(os.path.join(root, group))):
        for param in os.listdir(os.path.join(root, group, bench)):
            est = os.path.join(root, group, bench, param, "new", "estimates.json")
            if not os.path.exists(est):
                continue
            with open(est) as f:
                median = json.load(f)["median"]["point_estimate"]
            rows.setdefault(group, {})[bench] = median
            if bench not in cols:
                cols.append(bench)
print("| model | " + " | ".join(cols) + " |")
print("|---" * (len(cols) + 1) + "|")
for group, vals in rows.items():
    print(f"| {group} | " + " | ".join(f"{vals[c]:.0f}" if c in vals else "" for c in cols) + " |")
print("\nmedian ns per call")
