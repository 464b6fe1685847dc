#!/usr/bin/env bash
# Everything outside Rust that some test needs, in one command (README, "Tests"). Without these
# the README's test command still passes: each test that needs one of them skips, naming it.
#   deploy/install-test-tools.sh            # both parts
#   deploy/install-test-tools.sh --system   # Debian packages only (needs root)
#   deploy/install-test-tools.sh --python   # PyPI packages only, into the python3 on the PATH
set -euo pipefail
part="${1:-all}"
case "$part" in all|--system|--python) ;; *) echo "usage: $0 [--system|--python]" >&2; exit 2 ;; esac
if [ "$part" != --python ]; then
  # openssl: the lab certificates (security, two hosts); iproute2: the two network namespaces
  # (root too); libc-bin: ldd, for the container images; chromium + chromium-driver: the
  # console's browser test
  missing=()
  command -v openssl >/dev/null || missing+=(openssl)
  command -v ip >/dev/null || missing+=(iproute2)
  command -v ldd >/dev/null || missing+=(libc-bin)
  [ -x /usr/bin/chromium ] || missing+=(chromium)
  [ -x /usr/bin/chromedriver ] || missing+=(chromium-driver)
  if ((${#missing[@]})); then
    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
  fi
fi
if [ "$part" != --system ]; then
  # the independent oracles: rigid-body dynamics (numpy, pin), rmw_zenoh's wire (eclipse-zenoh,
  # rosbags, xxhash), run.mcap (mcap, zstandard, jsonschema), the live view's and the console's
  # clients (websockets, selenium); an arm nobody here wrote (mujoco) and the Panda's collision
  # meshes for it (example-robot-data)
  python3 -m pip install --quiet --disable-pip-version-check \
    numpy pin eclipse-zenoh==1.10.2 rosbags xxhash mcap zstandard jsonschema websockets selenium \
    mujoco example-robot-data
fi
