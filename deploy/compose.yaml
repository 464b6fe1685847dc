# Two sites joined by one link (docker-compose 1.29; `teleop compose` fills the variables, builds
# the images first with `teleop images`, and tears everything down afterwards).
#
#   operator site (network `operator`)      wan (network `wan`)       remote site (network `remote`)
#   sim-arm-left, master-station  ->  router-operator <- link <- router-remote  <-  sim-arm-right, slave-station
#
# - Every network is internal: nothing here reaches beyond the networks compose creates.
# - The stations and arms are zenoh clients of their site's router only, scouting off, over
#   QUIC with mutual TLS 1.3 (the lab CA and certificates in $TELEOP_CERTS). Not zenoh's `tls/`
#   links: in zenoh 1.10.2 those share one TLS stream between the read and the write task
#   (eclipse-zenoh/zenoh#2557), and here master-station and teleop-router died in their tx-0
#   thread (invalid opcode, then a general protection fault in libc) within 8-25 s of a run. Each router enforces its site's
#   access control, deny by default (`teleop-router --site ... --print-acl` shows it).
# - The routers are joined only through `link`, a user-space UDP relay (delay, jitter, loss
#   that really drops datagrams, bandwidth, partitions; schedule in /data/link.schedule, control
#   port 127.0.0.1:7070 inside its container: `docker exec <link> /bin/teleop-link ctl cut`).
#   QUIC's TLS runs end to end through it: router-remote verifies router-operator's certificate,
#   which carries the SAN DNS:link.
# - /data is the run's processes/ folder: each process's file, trace, report; the link's report.

x-process: &process
  user: "${TELEOP_UID:-0}:${TELEOP_GID:-0}"
  # real-time scheduling where the host allows it: CAP_SYS_NICE, which a root user in the
  # container has (the processes ask with --rt-priority; a refusal is logged and reported as
  # rt_priority 0 in summary.json's timing). An rtprio ulimit for other users is not set: a
  # docker daemon without the right to raise it (this machine's) cannot start the container.
  cap_add: [SYS_NICE]
  environment:
    RUST_LOG: "${TELEOP_RUST_LOG:-warn}"
  volumes:
    - "${TELEOP_RUN:?TELEOP_RUN: the run's processes folder}:/data"
    - "${TELEOP_CERTS:?TELEOP_CERTS: the folder of make-certs.sh}:/certs:ro"

services:
  router-operator:
    <<: *process
    image: itasc-teleop/router:latest
    command: [--site, operator, --rt-priority, "${TELEOP_ROUTER_RT_PRIORITY:-0}", --listen, "quic/0.0.0.0:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/router-operator.pem, --tls-key, /certs/router-operator.key]
    networks: [operator, wan]

  link:
    <<: *process
    image: itasc-teleop/link:latest
    command: [run, --udp, --listen, "0.0.0.0:7447", --upstream, "router-operator:7447", --control, "127.0.0.1:7070",
              --delay-ms, "${LINK_DELAY_MS:-0}", --jitter-ms, "${LINK_JITTER_MS:-0}", --loss, "${LINK_LOSS:-0}",
              --rate-kbps, "${LINK_RATE_KBPS:-0}", --seed, "${LINK_SEED:-1}",
              --epoch-unix, "${TELEOP_EPOCH:?TELEOP_EPOCH: the run's epoch, Unix s}",
              --schedule, /data/link.schedule, --report, /data/link.json]
    networks: [wan]
    depends_on: [router-operator]

  router-remote:
    <<: *process
    image: itasc-teleop/router:latest
    command: [--site, remote, --rt-priority, "${TELEOP_ROUTER_RT_PRIORITY:-0}", --listen, "quic/0.0.0.0:7447", --connect, "quic/link:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/router-remote.pem, --tls-key, /certs/router-remote.key]
    networks: [remote, wan]
    depends_on: [link]

  sim-arm-left:
    <<: *process
    image: itasc-teleop/sim-arm:latest
    command: [--config, /data/sim-arm-left.toml, --trace, /data/sim-arm-left.csv, --report, /data/sim-arm-left.json, --rt-priority, "${TELEOP_ARM_RT_PRIORITY:-0}",
              --mode, client, --connect, "quic/router-operator:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/sim-arm-left.pem, --tls-key, /certs/sim-arm-left.key]
    networks: [operator]
    depends_on: [router-operator]

  master-station:
    <<: *process
    image: itasc-teleop/master-station:latest
    command: [--config, /data/master-station.toml, --trace, /data/master-station.csv, --report, /data/master-station.json, --rt-priority, "${TELEOP_RT_PRIORITY:-0}",
              --mode, client, --connect, "quic/router-operator:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/master-station.pem, --tls-key, /certs/master-station.key]
    networks: [operator]
    depends_on: [router-operator]

  sim-arm-right:
    <<: *process
    image: itasc-teleop/sim-arm:latest
    command: [--config, /data/sim-arm-right.toml, --trace, /data/sim-arm-right.csv, --report, /data/sim-arm-right.json, --rt-priority, "${TELEOP_ARM_RT_PRIORITY:-0}",
              --mode, client, --connect, "quic/router-remote:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/sim-arm-right.pem, --tls-key, /certs/sim-arm-right.key]
    networks: [remote]
    depends_on: [router-remote]

  slave-station:
    <<: *process
    image: itasc-teleop/slave-station:latest
    command: [--config, /data/slave-station.toml, --trace, /data/slave-station.csv, --report, /data/slave-station.json, --rt-priority, "${TELEOP_RT_PRIORITY:-0}",
              --mode, client, --connect, "quic/router-remote:7447", --no-multicast-scouting,
              --tls-ca, /certs/ca.pem, --tls-cert, /certs/slave-station.pem, --tls-key, /certs/slave-station.key]
    networks: [remote]
    depends_on: [router-remote]

networks:
  operator:
    internal: true
  remote:
    internal: true
  wan:
    internal: true
