#!/bin/sh
# Issue 21's scaling study: `teleop fleet` at N pairs, on loopback (one router) and on the
# compose stack (two routers and the link, LINK_MS one way), at 100 Hz for DURATION s, and on
# loopback at 1 kHz for 20 s. Each point's fleet.json and fleet.md go to OUT/<mode>-<rate>hz-n<N>/;
# the run folders (traces) to RUNS. Then deploy/fleet_study.py draws docs/fleet-scaling.png and
# prints the table.
#   T=target/release/teleop sh deploy/fleet-study.sh
#   NS="1 2" MODES=loopback sh deploy/fleet-study.sh       (a part of it)
set -e
T=${T:-"cargo run -q -p deploy --bin teleop --"}
OUT=${OUT:-deploy/results/fleet}
RUNS=${RUNS:-runs/fleet-study}
NS=${NS:-"1 2 4 8 16"}
NS_1KHZ=${NS_1KHZ:-"1 2 4"}
MODES=${MODES:-"loopback compose"}
DURATION=${DURATION:-60}
LINK_MS=${LINK_MS:-20}
mkdir -p "$OUT" "$RUNS"
point() { # mode rate n duration [flags]
  mode=$1; rate=$2; n=$3; dur=$4; shift 4
  name="$mode-${rate}hz-n$n"
  echo "[fleet-study] $name: $n pairs, $mode, $rate Hz, $dur s" >&2
  rm -rf "$RUNS/$name"
  driver=$mode; [ "$mode" = loopback ] && driver=processes
  if $T fleet teleop --pairs "$n" --driver "$driver" --rate-hz "$rate" --duration "$dur" --out "$RUNS/$name" "$@" \
      > "$RUNS/$name.log" 2>&1; then
    mkdir -p "$OUT/$name"
    cp "$RUNS/$name/fleet.json" "$RUNS/$name/fleet.md" "$OUT/$name/"
    tail -n 1 "$OUT/$name/fleet.md" >&2
  else
    echo "[fleet-study] $name failed: see $RUNS/$name.log" >&2
    tail -n 5 "$RUNS/$name.log" >&2
  fi
}
for mode in $MODES; do
  for n in $NS; do
    if [ "$mode" = compose ]; then point compose 100 "$n" "$DURATION" --link-delay-ms "$LINK_MS"
    else point loopback 100 "$n" "$DURATION"; fi
  done
done
case " $MODES " in *" loopback "*) for n in $NS_1KHZ; do point loopback 1000 "$n" 20; done ;; esac
python3 deploy/fleet_study.py "$OUT" docs/fleet-scaling.png | tee "$OUT/table.md"
