#!/bin/sh
# Issue 20's grid: one-way latency {0 .. 500} ms × jitter {0, 20 % of the latency} × loss
# {0, 5, 10 %} × 2 seeds, 60 s in virtual time, in teleop, fixture, stiffness and release, for
# each way of running the pair under delay. Each sweep writes runs/delay-grid/<mode>/<scenario>/
# with sweep.csv, sweep.md, sweep.png and one folder per point; deploy/delay_grid.py gathers them
# into one table and one plot. About 20 minutes on two cores with a release build
# (T="target/release/teleop" sh deploy/delay-grid.sh).
set -e
T=${T:-"cargo run -q --release -p deploy --bin teleop --"}
OUT=${OUT:-runs/delay-grid}
GRID="--latencies-ms 0,20,50,100,150,200,300,500 --jitter-frac 0,0.2 --loss 0,0.05,0.1 --seeds 2 --duration 60"
for sc in teleop fixture stiffness release; do
  # the default: the master's local model under delay (teleop.delay.strategy = mediated)
  $T sweep $sc $GRID --out $OUT/default/$sc
  # the same with no engagement cap at all
  $T sweep $sc $GRID --set supervision.ramp_s=0 --out $OUT/ramp0/$sc
  # plain position-position, the control
  $T sweep $sc $GRID --set teleop.delay.strategy=direct --set teleop.delay.guard=false --out $OUT/plain/$sc
  # the passivity layer of before (station ports)
  $T sweep $sc $GRID --set teleop.delay.strategy=direct --set teleop.delay.guard=false --set teleop.passivity=tdpa --out $OUT/tdpa/$sc
  # the Smith-style predictor
  $T sweep $sc $GRID --set teleop.delay.strategy=predicted --set teleop.delay.guard=false --out $OUT/predicted/$sc
done
