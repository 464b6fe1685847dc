#!/bin/sh
# Issue 21's 1 kHz timing check: RUNS consecutive 20 s `teleop` runs as four processes at
# 1 kHz, each process's period jitter p99 and the arms' measurement → setpoint p99 per run
# (from each run's summary.json), and whether every run met 200 µs and 1 ms. With WRITE_GB set,
# a file of that many GB is written beside each run (dd, through the page cache: the disk's
# writeback load). Targets: jitter p99 ≤ 200 µs and meas → setpoint p99 ≤ 1 ms in every run;
# with the write, ≤ 500 µs and stable. Each line also gives the overruns, the trace rows the
# writer threads dropped, and the cycles each station held because the host was not keeping up.
#   T=target/release/teleop RUNS=5 sh deploy/timing-1khz.sh
#   WRITE_GB=6 RUNS=1 sh deploy/timing-1khz.sh
set -e
T=${T:-"cargo run -q -p deploy --bin teleop --"}
RUNS=${RUNS:-5}
OUT=${OUT:-runs/timing-1khz}
WRITE_GB=${WRITE_GB:-0}
JITTER_MAX=${JITTER_MAX:-200}
[ "$WRITE_GB" != 0 ] && JITTER_MAX=${JITTER_MAX_WRITE:-500}
mkdir -p "$OUT"
fail=0
for i in $(seq 1 "$RUNS"); do
  dd_pid=
  if [ "$WRITE_GB" != 0 ]; then
    dd if=/dev/zero of="$OUT/big.bin" bs=1M count=$((WRITE_GB * 1024)) 2>/dev/null &
    dd_pid=$!
  fi
  echo "[timing-1khz] run $i of $RUNS$( [ "$WRITE_GB" != 0 ] && echo ", writing $WRITE_GB GB beside it")" >&2
  $T run teleop --rate-hz 1000 --duration 20 --out "$OUT/run-$i" > "$OUT/run-$i.log" 2>&1 || true
  if [ -n "$dd_pid" ]; then kill "$dd_pid" 2>/dev/null || true; wait "$dd_pid" 2>/dev/null || true; rm -f "$OUT/big.bin"; fi
  python3 - "$OUT/run-$i/summary.json" "$i" "$JITTER_MAX" <<'PY' || fail=1
import json, sys
path, run, jmax = sys.argv[1], sys.argv[2], float(sys.argv[3])
try:
    s = json.load(open(path))
except (OSError, ValueError) as e:
    print(f"run {run}: no summary ({e})")
    sys.exit(1)
t = s["timing"]
procs = [p for p in ("master", "slave", "sim_left", "sim_right") if t.get(p)]
jit = {p: t[p]["period_jitter_us_p99"] for p in procs}
m2s = [t[p]["meas_to_setpoint_us_p99"] for p in procs if "meas_to_setpoint_us_p99" in t[p]]
over = {p: t[p]["overruns"] for p in procs}
dropped = {p: t[p].get("trace_rows_dropped", 0) for p in procs}
held = {p: t[p].get("overloaded_cycles", 0) for p in ("master", "slave") if p in procs}
ok = s["stable"] and max(jit.values()) <= jmax and max(m2s) <= 1000 and len(procs) == 4
print(f"run {run}: stable={s['stable']} jitter_p99_us=" + "/".join(f"{jit[p]:.0f}" for p in procs)
      + f" meas_to_setpoint_p99_us=" + "/".join(f"{v:.0f}" for v in m2s)
      + " overruns=" + "/".join(str(over[p]) for p in procs)
      + " trace_rows_dropped=" + "/".join(str(dropped[p]) for p in procs)
      + " overloaded_cycles=" + "/".join(str(held[p]) for p in held)
      + (" ok" if ok else " MISSED"))
sys.exit(0 if ok else 1)
PY
done
[ "$fail" = 0 ] && echo "[timing-1khz] all $RUNS runs met the targets" >&2 || { echo "[timing-1khz] some runs missed" >&2; exit 1; }
