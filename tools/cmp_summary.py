"""Compares two summary.json files field by field, all fields but the measured seconds (any key ending in `seconds`), and lists what differs.
Usage: python3 cmp_summary.py BEFORE AFTER"""
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
diffs = []
def walk(x, y, path):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) | set(y)):
            if k.endswith("seconds"):
                continue
            if k not in x: diffs.append(("added", path + "/" + k)); continue
            if k not in y: diffs.append(("removed", path + "/" + k)); continue
            walk(x[k], y[k], path + "/" + k)
    elif isinstance(x, list) and isinstance(y, list) and len(x) == len(y):
        for i, (u, v) in enumerate(zip(x, y)):
            walk(u, v, f"{path}[{i}]")
    elif x != y:
        diffs.append(("changed", path))
walk(a, b, "")
import collections, re
kinds = collections.Counter((k, re.sub(r"\[\d+\]", "[]", p)) for k, p in diffs)
for (k, p), n in sorted(kinds.items()):
    print(f"{k:8s} {n:5d}  {p}")
print("total", len(diffs))
