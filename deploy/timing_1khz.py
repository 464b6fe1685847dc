#!/usr/bin/env python3
"""Plot deploy/results/timing-1khz/runs.csv (written from deploy/timing-1khz.sh's summaries):
each run's worst process p99 period jitter, by set, against the 200 µs and 500 µs targets.

usage: python3 deploy/timing_1khz.py [runs.csv] [out.png]
"""
import csv
import sys

src = sys.argv[1] if len(sys.argv) > 1 else "deploy/results/timing-1khz/runs.csv"
out = sys.argv[2] if len(sys.argv) > 2 else "docs/timing-1khz.png"
rows = list(csv.DictReader(open(src)))
sets = []
for r in rows:
    if r["set"] not in sets:
        sets.append(r["set"])
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(11, 4.8))
procs = ["master", "slave", "sim_left", "sim_right"]
for i, s in enumerate(sets):
    rs = [r for r in rows if r["set"] == s]
    for k, r in enumerate(rs):
        x = i + (k - (len(rs) - 1) / 2) * 0.12
        worst = max(float(r[f"{p}_jitter_p99_us"]) for p in procs)
        held = r["overloaded_cycles_master"] not in ("", "0")
        ax.scatter([x], [worst], color="tab:red" if r["stable"] != "True" else "tab:blue",
                   marker="s" if held else "o", s=36)
ax.axhline(200, color="tab:green", ls="--", label="200 µs: target, quiet")
ax.axhline(500, color="tab:orange", ls="--", label="500 µs: target, 6 GB written beside")
ax.set_yscale("log")
ax.set_xticks(range(len(sets)))
ax.set_xticklabels([s.replace(": ", ":\n").replace(") ", ")\n") for s in sets], fontsize=7)
ax.set_ylabel("worst process p99 period jitter [µs]")
ax.set_title("1 kHz, four processes, 20 s teleop: one dot per run (square: the stations held, overloaded)")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=110)
print(f"wrote {out}")
