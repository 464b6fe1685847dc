#!/bin/sh
# The stability map of the README (teleop, 60 s in virtual time). Each sweep writes its folder
# under runs/map/ with sweep.csv, sweep.md, sweep.png and one folder per point.
set -e
T=${T:-"cargo run -q -p deploy --bin teleop --"}
# the map as it was measured: plain position-position under delay (`teleop.delay.strategy=direct`,
# without the range guard that hands it to the local model past 20 ms)
D="--set teleop.delay.strategy=direct --set teleop.delay.guard=false"
L=0,10,20,30,40,50,75,100,150,200
P="--vary teleop.passivity=off,tdpa"
$T sweep teleop --latencies-ms $L $P $D --out runs/map/base
$T sweep teleop --latencies-ms $L --jitter-ms 5 --loss 0.05 $P $D --out runs/map/jit5
$T sweep teleop --latencies-ms 20,50,100,200 --jitter-ms 20 $P --seeds 2 $D --out runs/map/jit20
$T sweep teleop --latencies-ms $L $P --vary loops.b.weight=0.5,0.25,0.1 $D --out runs/map/wb
$T sweep teleop --latencies-ms 0,10,20,50,100,200 --set teleop.passivity=tdpa_channel --vary loops.b.weight=1,0.5,0.25,0.1 $D --out runs/map/wb-channel
$T sweep teleop --latencies-ms $L $P --vary object.stiffness=1000,20000 $D --out runs/map/object
$T sweep teleop --latencies-ms 0,20,50,100,200 $P --rate-hz 1000 $D --out runs/map/1khz
$T sweep teleop --latencies-ms 0,50,100,200 --vary teleop.reservoir_j=0.005,0.02,0.1 --set teleop.passivity=tdpa $D --out runs/map/reservoir
$T sweep teleop --latencies-ms 0,50,100,200 --vary loops.b.feed_forward=1,0.5,0 $D --out runs/map/feed-forward
