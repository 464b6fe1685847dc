#!/usr/bin/env bash
# A lab CA and one certificate per process and router, for mutual TLS between the stations, the
# arms and the two sites' routers.
#
#   deploy/certs/make-certs.sh OUT_DIR [NAME[=SAN,SAN...]] ...
#
# OUT_DIR gets ca.pem and ca.key (keep ca.key off the robots), and NAME.pem / NAME.key for each
# of: sim-arm-left master-station router-operator sim-arm-right slave-station router-remote
# operator-console (the clutch),
# plus any other NAME given (e.g. a visitor). A certificate's common name is its identity: the
# routers' access control allows each name only its own keys. Every certificate has the SANs
# DNS:NAME, DNS:localhost, IP:127.0.0.1; add the addresses the others use to reach it, e.g.
#   router-operator=IP:10.0.0.1,DNS:master-host     (the slave site's router connects there)
# The certificates are EC P-256, valid 365 days, for both server and client use.
set -euo pipefail
if [[ $# -lt 1 || "$1" == -* ]]; then
  sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
command -v openssl >/dev/null || { echo "make-certs.sh: openssl not found (apt-get install openssl)" >&2; exit 1; }
out="$1"; shift
mkdir -p "$out"
declare -A extra
names=(sim-arm-left master-station router-operator sim-arm-right slave-station router-remote operator-console)
for arg in "$@"; do
  name="${arg%%=*}"
  [[ "$name" =~ ^[A-Za-z0-9._-]+$ ]] || { echo "make-certs.sh: bad name '$name' in '$arg'" >&2; exit 2; }
  if [[ "$arg" == *=* ]]; then
    sans="${arg#*=}"
    [[ "$sans" =~ ^((DNS|IP):[A-Za-z0-9.:_-]+,?)+$ ]] || { echo "make-certs.sh: bad SAN list '$sans' for $name (DNS:x or IP:x, comma-separated)" >&2; exit 2; }
    extra[$name]="$sans"
  fi
  [[ " ${names[*]} " == *" $name "* ]] || names+=("$name")
done
if [[ ! -s "$out/ca.pem" ]]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 3650 \
    -keyout "$out/ca.key" -out "$out/ca.pem" -subj "/CN=itasc-teleop lab CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
fi
for name in "${names[@]}"; do
  sans="DNS:$name,DNS:localhost,IP:127.0.0.1${extra[$name]:+,${extra[$name]}}"
  ext="$(mktemp)"
  printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=%s\n' "$sans" > "$ext"
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$out/$name.key" \
    -out "$out/$name.csr" -subj "/CN=$name" 2>/dev/null
  openssl x509 -req -in "$out/$name.csr" -CA "$out/ca.pem" -CAkey "$out/ca.key" -CAcreateserial \
    -days 365 -out "$out/$name.pem" -extfile "$ext" 2>/dev/null
  rm -f "$out/$name.csr" "$ext"
  echo "$out/$name.pem  CN=$name  $sans"
done
chmod 600 "$out"/*.key
