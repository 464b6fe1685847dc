#!/usr/bin/env bash
# Issue 40's contact transparency baseline (docs/results.md, "Contact transparency"): `teleop`
# at 0 / 200 / 500 ms with 20 % jitter and 5 % loss (2 seeds), on objects of 500 N/m and 50 kN/m
# and on one tilted 15° about y; `stiffness` (the 2 N push) at 0 / 200 / 500 ms on the three
# objects, 60 s. Virtual time; each sweep writes sweep.csv, sweep.md and sweep.png.
set -e
T=${T:-"cargo run -q --release -p deploy --bin teleop --"}
OUT=${OUT:-runs/contact}
GRID="--latencies-ms 0,200,500 --jitter-frac 0.2 --loss 0.05"
$T sweep teleop $GRID --seeds 2 --out $OUT/teleop
$T sweep teleop $GRID --vary object.stiffness=500,50000 --out $OUT/teleop-objects
$T sweep teleop $GRID --set 'object.normal=[-0.966,0.0,0.259]' --out $OUT/teleop-tilted
$T sweep stiffness --latencies-ms 0,200,500 --duration 60 --vary object.stiffness=500,5000,50000 --out $OUT/stiffness
