#!/usr/bin/env python3
"""The README's benchmark table from criterion's own medians (target/criterion/*/new/estimates.json),
each with its ratio to a 1 kHz period (1 ms). Run after the cargo bench commands of the README."""
import json, os, sys
target = os.environ.get("CARGO_TARGET_DIR", "target")
root = os.path.join(target, "criterion")
rows = []
for name in sorted(os.listdir(root)) if os.path.isdir(root) else []:
    est = os.path.join(root, name, "new", "estimates.json")
    if os.path.exists(est):
        m = json.load(open(est))["median"]
        rows.append((name, m["point_estimate"] / 1e3, m["confidence_interval"]["lower_bound"] / 1e3, m["confidence_interval"]["upper_bound"] / 1e3))
if not rows:
    sys.exit(f"no criterion results under {root}: run the README's cargo bench commands first")
print("| benchmark | median µs (95 % CI) | share of a 1 kHz period |")
print("|---|---|---|")
for name, med, lo, hi in rows:
    print(f"| `{name}` | {med:.2f} ({lo:.2f}-{hi:.2f}) | {med / 1000:.2%} |")
