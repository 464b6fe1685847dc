#!/usr/bin/env python3
"""Before/after of every figure: run the same virtual-time runs with two `teleop` binaries and
compare every leaf of summary.json's figures, bit for bit.

    deploy/summaries_equal.py BEFORE_TELEOP AFTER_TELEOP [--out DIR]

The runs: every scenario at its defaults, `teleop` at 100 ms each way and at 1 kHz, and
`stiffness` with a motion scale. The figures compared are summary.json's `stable`, `metrics`,
`checks`, `stability`, `forces`, `delay` and `faults`; `timing` (wall clock) is not a figure.
A key only one side has is listed as new or gone, not as a difference. Exit 1 on a difference.
"""
import argparse, json, os, subprocess, sys

RUNS = [
    ("backdrive", []), ("teleop", []), ("fixture", []), ("admittance", []), ("stiffness", []),
    ("force-limit", []), ("release", []),
    ("teleop", ["--channel-latency-ms", "100"]),
    ("teleop", ["--rate-hz", "1000", "--duration", "20"]),
    ("stiffness", ["--set", "teleop.scale=0.8"]),
]
KEYS = ["stable", "metrics", "checks", "stability", "forces", "delay", "faults"]


def leaves(v, path=""):
    if isinstance(v, dict):
        for k, x in v.items():
            yield from leaves(x, f"{path}.{k}" if path else k)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield from leaves(x, f"{path}[{i}]")
    else:
        yield path, v


def run(binary, scenario, args, out):
    cmd = [binary, "run", scenario, "--in-process", "--out", out, *args]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    return {p: v for k in KEYS if k in s for p, v in leaves(s[k], k)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--out", default="runs/summaries-equal")
    a = ap.parse_args()
    total, differ, new, gone = 0, [], set(), set()
    for i, (sc, args) in enumerate(RUNS):
        name = f"{i:02d}-{sc}"
        print(f"[{i + 1}/{len(RUNS)}] {sc} {' '.join(args)}", flush=True)
        b = run(a.before, sc, args, os.path.join(a.out, "before", name))
        f = run(a.after, sc, args, os.path.join(a.out, "after", name))
        for k in b.keys() & f.keys():
            total += 1
            same = b[k] == f[k] or (isinstance(b[k], float) and b[k] != b[k] and f[k] != f[k])
            if not same:
                differ.append((name, k, b[k], f[k]))
        new |= {k for k in f.keys() - b.keys()}
        gone |= {k for k in b.keys() - f.keys()}
    for name, k, x, y in differ:
        print(f"DIFFERS {name} {k}: {x!r} -> {y!r}")
    print(f"new figures: {sorted(new)}")
    print(f"gone figures: {sorted(gone)}")
    print(f"{total} figures in {len(RUNS)} runs, {len(differ)} differ")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
