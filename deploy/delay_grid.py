#!/usr/bin/env python3
"""Gather deploy/delay-grid.sh's sweeps into one table (markdown, stdout) and one plot.

usage: python3 deploy/delay_grid.py [runs/delay-grid] [docs/delay-grid.png]

Reads <grid>/<mode>/<scenario>/sweep.csv (written by `teleop sweep`). Every figure is the
sweep's own: the verdict, the energy handed back at the ports and the free-motion figures are
measured on the arm simulators' ground truth. The plot needs matplotlib; the table does not.
"""
import csv
import os
import sys

MODES = [
    ("default", "default (mediated)"),
    ("ramp0", "default, no cap (ramp_s = 0)"),
    ("plain", "plain position-position"),
    ("tdpa", "tdpa (station ports)"),
    ("predicted", "predicted (Smith)"),
]
SCENARIOS = ["teleop", "fixture", "stiffness", "release"]


def rows(grid, mode, scenario):
    path = os.path.join(grid, mode, scenario, "sweep.csv")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return list(csv.DictReader(f))


def num(r, k):
    v = r.get(k, "")
    return float(v) if v not in ("", "NaN", "nan") else float("nan")


def table(grid):
    out = ["| mode | scenario | points | stable | largest energy handed back (J) | points over 0.05 J | "
           "largest cap share after 2 ramps | releases at rest in 2 s |",
           "|---|---|---|---|---|---|---|---|"]
    for mode, label in MODES:
        for sc in SCENARIOS:
            rs = rows(grid, mode, sc)
            if rs is None:
                continue
            stable = sum(r["stable"] == "true" for r in rs)
            ret = max(num(r, "ports_returned_max_j") for r in rs)
            over = sum(num(r, "ports_returned_max_j") > 0.05 for r in rs)
            cap = max(num(r, "cap_share_after_two_ramps") for r in rs)
            rel = [r["releases_at_rest"] for r in rs if r.get("releases_at_rest")]
            rel_s = f"{sum(x == 'true' for x in rel)}/{len(rel)}" if rel else "-"
            unstable_at = sorted({float(r["latency_ms"]) for r in rs if r["stable"] != "true"})
            where = f" (✗ at {', '.join(f'{l:g}' for l in unstable_at)} ms)" if unstable_at else ""
            out.append(f"| {label} | {sc} | {len(rs)} | {stable}/{len(rs)}{where} | {ret:.3f} | {over} | "
                       f"{cap:.3f} | {rel_s} |")
    return "\n".join(out)


def free_motion(grid):
    """Free motion of `teleop` (t = 5-30 s), no jitter, no loss, seed 1, per latency."""
    out = {}
    for mode, _ in MODES:
        rs = rows(grid, mode, "teleop")
        if rs is None:
            continue
        pts = sorted((num(r, "latency_ms"), num(r, "free_hand_force_rms_n"), num(r, "free_aligned_error_rms_m"),
                      r["stable"] == "true") for r in rs
                     if num(r, "jitter_ms") == 0 and num(r, "loss") == 0 and r["seed"] == "1")
        out[mode] = pts
    return out


def free_table(fm):
    lats = sorted({p[0] for pts in fm.values() for p in pts})
    head = "| mode | " + " | ".join(f"{l:g} ms" for l in lats) + " |"
    out = ["Free motion of `teleop` (t = 5-30 s), no jitter or loss: hand force RMS (N) / slave real vs "
           "master real time-aligned (mm); ✗ = unstable run", "", head, "|---|" + "---|" * len(lats)]
    for mode, label in MODES:
        if mode not in fm:
            continue
        by = {p[0]: p for p in fm[mode]}
        cells = []
        for l in lats:
            p = by.get(l)
            cells.append("-" if p is None else f"{p[1]:.2f} / {p[2] * 1e3:.1f}{'' if p[3] else ' ✗'}")
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def plot(grid, fm, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    for mode, label in MODES:
        if mode not in fm:
            continue
        pts = fm[mode]
        x = [p[0] for p in pts]
        for a, k, scale in [(ax[0], 1, 1.0), (ax[1], 2, 1e3)]:
            style = "--" if mode == "ramp0" else "-"
            a.plot(x, [p[k] * scale for p in pts], marker="o", linestyle=style, label=label)
            bad = [(p[0], p[k] * scale) for p in pts if not p[3]]
            if bad:
                a.scatter(*zip(*bad), marker="x", s=80, color="k", zorder=5)
        # stable share per latency over the four scenarios, every jitter, loss and seed
        share = {}
        for sc in SCENARIOS:
            for r in rows(grid, mode, sc) or []:
                s = share.setdefault(num(r, "latency_ms"), [0, 0])
                s[0] += r["stable"] == "true"
                s[1] += 1
        ls = sorted(share)
        style = "--" if mode == "ramp0" else "-"
        ax[2].plot(ls, [share[l][0] / share[l][1] for l in ls], marker="o", linestyle=style, label=label)
    ax[0].set_title("teleop free motion: hand force RMS (N)")
    ax[1].set_title("teleop free motion: slave real vs master real at t - L (mm)")
    ax[2].set_title("share of stable runs (4 scenarios, jitter, loss, seeds)")
    for a in ax:
        a.set_xlabel("one-way latency (ms)")
        a.grid(alpha=0.3)
    ax[0].set_ylim(0, 12)
    ax[1].set_ylim(0, 60)
    ax[2].set_ylim(-0.05, 1.05)
    ax[2].legend(fontsize=8)
    fig.suptitle("Issue 20 grid, 60 s virtual time per run; crosses: unstable (the default and its no-cap run coincide)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    grid = sys.argv[1] if len(sys.argv) > 1 else "runs/delay-grid"
    png = sys.argv[2] if len(sys.argv) > 2 else os.path.join(grid, "delay-grid.png")
    print(table(grid))
    print()
    fm = free_motion(grid)
    print(free_table(fm))
    try:
        plot(grid, fm, png)
        print(f"\n(plot: {png})")
    except ImportError:
        print("\n(no matplotlib: no plot)")


if __name__ == "__main__":
    main()
