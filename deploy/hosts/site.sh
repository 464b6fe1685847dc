#!/usr/bin/env bash
# One site of a two-host run: its router, its arm and its station, started here, on this host.
#
#   deploy/hosts/site.sh operator|remote
#
# Environment (see deploy/README.md, "Two hosts"):
#   BIN            folder with sim-arm, master-station, slave-station, teleop-router
#   PLAN           folder written by `teleop plan` (the four .toml files; copy it to both hosts)
#   CERTS          folder written by deploy/certs/make-certs.sh (ca.pem and this site's .pem/.key)
#   OUT            where the traces, reports and logs go (default: ./site-out)
#   OPERATOR_HOST  the operator (master) host's address, e.g. 10.0.0.1; the remote site's router
#                  connects there over QUIC with mutual TLS (UDP port PORT) (the router-operator certificate must carry it)
#   LISTEN_ADDR    this host's address for the router (default 0.0.0.0)
#   PORT           the routers' port (default 7447)
# The station and the arm are clients of this site's router only (quic/127.0.0.1), scouting off.
# Stops (and stops what it started) when the run ends, or on Ctrl-C.
set -euo pipefail
site="${1:-}"
case "$site" in
  operator) arm=sim-arm-left; station=master-station; router=router-operator ;;
  remote) arm=sim-arm-right; station=slave-station; router=router-remote ;;
  *) echo "usage: $0 operator|remote" >&2; exit 2 ;;
esac
: "${BIN:?BIN: folder of the binaries}" "${PLAN:?PLAN: folder of teleop plan}" "${CERTS:?CERTS: folder of make-certs.sh}"
OUT="${OUT:-./site-out}"; PORT="${PORT:-7447}"; LISTEN_ADDR="${LISTEN_ADDR:-0.0.0.0}"
mkdir -p "$OUT"
tls() { echo --tls-ca "$CERTS/ca.pem" --tls-cert "$CERTS/$1.pem" --tls-key "$CERTS/$1.key"; }
connect=()
if [[ "$site" == remote ]]; then
  : "${OPERATOR_HOST:?OPERATOR_HOST: the address of the operator host}"
  connect=(--connect "quic/$OPERATOR_HOST:$PORT")
fi
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait || true; }
trap cleanup EXIT INT TERM
"$BIN/teleop-router" --site "$site" --listen "quic/$LISTEN_ADDR:$PORT" "${connect[@]}" --no-multicast-scouting \
  $(tls "$router") > "$OUT/$router.log" 2>&1 &
pids+=($!)
for name in "$arm" "$station"; do
  bin="$name"; [[ "$name" == sim-arm-* ]] && bin=sim-arm
  "$BIN/$bin" --config "$PLAN/$name.toml" --trace "$OUT/$name.csv" --report "$OUT/$name.json" \
    --mode client --connect "quic/127.0.0.1:$PORT" --no-multicast-scouting $(tls "$name") > "$OUT/$name.log" 2>&1 &
  pids+=($!)
done
echo "[site.sh] $site: $router, $arm, $station running; logs in $OUT"
# the run ends when the arm and the station have stopped (at the plan's duration)
wait "${pids[1]}" "${pids[2]}"
