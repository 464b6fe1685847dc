"""Issue 21's scaling study from the fleet.json files of deploy/fleet-study.sh: a table (stdout)
and a plot of each figure against the number of pairs N.

    python3 deploy/fleet_study.py deploy/results/fleet docs/fleet-scaling.png
"""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(root):
    rows = []
    for path in sorted(glob.glob(os.path.join(root, "*", "fleet.json"))):
        with open(path) as f:
            rows.append(json.load(f))
    return rows


def series(rows):
    out = {}
    for r in rows:
        out.setdefault((r.get("driver") or r["mode"], int(r["rate_hz"])), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r["pairs"])
    return out


def worst(r, key):
    s = r.get(key)
    return s["max"] if s else float("nan")


def infra(r, prefix):
    return [c for c in r["shared"]["infrastructure"] if c["name"].startswith(prefix)]


def table(groups):
    lines = [
        "| mode | rate | N | stable | pose age p99 worst [ms] | over link + period [ms] | pose age max [ms] "
        "| aligned error worst [mm] (× N=1) | sim error worst [mm] (× N=1) | jitter p99 worst [µs] | overruns "
        "| held cycles | CPU per pair [cores] | host busy [cores] | router(s) [cores] (busiest thread) | link per pair [kB/s] |",
        "|" + "---|" * 16,
    ]
    for (mode, rate), rs in sorted(groups.items()):
        base = rs[0] if rs[0]["pairs"] == 1 else None
        for r in rs:
            def ratio(key):
                w = worst(r, key)
                if base is None or not base.get(key):
                    return f"{w * 1e3:.2f}"
                return f"{w * 1e3:.2f} ({w / base[key]['max']:.2f}×)"
            routers = "; ".join(
                f"{c['cores']:.3f} ({c['busiest_thread_cores']:.3f})"
                for c in infra(r, "router") + infra(r, "teleop-router")
            )
            link = r.get("link_bytes_per_s_per_pair")
            lines.append(
                f"| {mode} | {rate} Hz | {r['pairs']} | {r['pairs_stable']}/{r['pairs']} "
                f"| {worst(r, 'pose_age_us_p99') / 1e3:.1f} | {r['pose_age_p99_over_link_ms']:.2f} "
                f"| {worst(r, 'pose_age_us_max') / 1e3:.1f} | {ratio('aligned_error_rms_m')} | {ratio('teleop_error_rms_m')} "
                f"| {worst(r, 'jitter_us_p99'):.0f} | {r['overruns']} | {r['overloaded_cycles']} "
                f"| {r['cpu_cores_per_pair']:.3f} | {r['shared']['host_busy_cores']:.2f} of {r['shared']['host_cores']} "
                f"| {routers} | {'–' if link is None else f'{link / 1e3:.1f}'} |"
            )
    return "\n".join(lines)


def plot(groups, path):
    fig, ax = plt.subplots(2, 3, figsize=(16, 9))
    panels = [
        ("pairs stable [%]", lambda r: 100.0 * r["pairs_stable"] / r["pairs"]),
        ("worst pose age p99 over link + period [ms]", lambda r: r["pose_age_p99_over_link_ms"]),
        ("worst aligned teleop error [mm]", lambda r: worst(r, "aligned_error_rms_m") * 1e3),
        ("worst period jitter p99 [µs]", lambda r: worst(r, "jitter_us_p99")),
        ("CPU: per pair, routers, host busy [cores]", None),
        ("link per pair, both ways [kB/s]", lambda r: (r.get("link_bytes_per_s_per_pair") or float("nan")) / 1e3),
    ]
    for a, (title, f) in zip(ax.flat, panels):
        a.set_title(title)
        a.set_xscale("log", base=2)
        a.set_xlabel("pairs N")
        a.grid(True, alpha=0.3)
        for (mode, rate), rs in sorted(groups.items()):
            n = [r["pairs"] for r in rs]
            label = f"{mode} {rate} Hz"
            if f is not None:
                ys = [f(r) for r in rs]
                if any(y == y for y in ys):
                    a.plot(n, ys, "o-", label=label)
            else:
                a.plot(n, [r["cpu_cores_per_pair"] for r in rs], "o-", label=f"{label}: per pair")
                a.plot(n, [r["shared"]["host_busy_cores"] for r in rs], "s--", label=f"{label}: host busy")
                ys = [sum(c["cores"] for c in infra(r, "router") + infra(r, "teleop-router")) for r in rs]
                a.plot(n, ys, "^:", label=f"{label}: router(s)")
        if title.startswith("CPU"):
            cores = max(r["shared"]["host_cores"] for rs in groups.values() for r in rs)
            a.axhline(cores, color="k", lw=0.8, ls=":", label=f"host: {cores} cores")
        if title.startswith("worst period") or title.startswith("worst pose"):
            a.set_yscale("symlog" if title.startswith("worst pose") else "log")
        a.legend(fontsize=7)
    fig.suptitle("teleop fleet: N independent pairs on one network (teleop scenario)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    root, png = sys.argv[1], sys.argv[2]
    groups = series(load(root))
    if not groups:
        sys.exit(f"no fleet.json under {root}")
    print(table(groups))
    plot(groups, png)
    print(f"\nwrote {png}", file=sys.stderr)


if __name__ == "__main__":
    main()
