# One ilot cell as containers (Debian's podman-compose, or docker compose): every service and the
# simulator on the host network, each on its own loopback ports (the port table of
# services/rpc/include/ilot/rpc/ports.h), mutual TLS from a certificate directory, the LUT cache
# and the mission database on named volumes (a restart or a re-created container loses nothing).
#   scripts/dev_certs.sh out/certs && chown -R 10001:10001 out/certs   # the image runs as uid 10001
#   deploy/containers/build-local.sh                                   # or podman build -f deploy/containers/Containerfile
#   export CONTAINERS_CONF=$PWD/deploy/containers/containers.conf ILOT_TLS_HOST_DIR=$PWD/out/certs
#   podman-compose --podman-path deploy/compose/podman-hostnet -f deploy/compose/compose.yaml up -d
#   ... -f deploy/compose/compose.yaml -f deploy/compose/mission.yaml up -d   # with the mission service
# (--podman-path: Debian 12's podman-compose 1.0.3 breaks `network_mode: host` without the shim.)
# Health: `podman healthcheck run ilot_planning_1` (podman schedules health checks with systemd
# timers only; without systemd they run on demand).
# Every ${ILOT_*} has the default shown; tests/deploy/container_test.py runs this file on free
# ports. The cell's own scenario: the services that read one mount ILOT_CELL_HOST_DIR (default:
# the repository's scenarios/) at /etc/ilot/cell, so ILOT_SCENARIO=/etc/ilot/cell/<file> runs a
# scenario of the plant's without a new image (as deploy/k8s's ConfigMap ilot-scenario); its
# robot model as an image path (model: /opt/ilot/robots/<file>). The cell is the scara-table scenario with planar planning on a 5 cm grid (as the
# safety integration test): cspace builds its LUT into the volume on first start (seconds).
version: "3"

x-ilot: &ilot
  image: ${ILOT_IMAGE:-localhost/ilot:latest}
  network_mode: host
  restart: unless-stopped
  stop_grace_period: 15s
  user: "10001:10001"
  read_only: true          # as readOnlyRootFilesystem in deploy/k8s (podman keeps /tmp a tmpfs)

volumes:
  luts: {}
  mission-db: {}

services:
  lut-job:
    <<: *ilot
    environment:
      ILOT_SERVICE: lut-job
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_LUT_JOB_PORT:-50061}
    command: [/usr/local/bin/lut-job, --cache, /var/lib/ilot/luts/cache,
              --listen, "127.0.0.1:${ILOT_LUT_JOB_PORT:-50061}",
              --metrics-listen, "127.0.0.1:${ILOT_LUT_JOB_METRICS:-9461}"]
    volumes:
      - luts:/var/lib/ilot/luts
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: &health
      test: ["CMD", "/usr/local/bin/ilot-healthcheck"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 60s

  ilot-sim:
    <<: *ilot
    environment:
      ILOT_SERVICE: ilot-sim
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_SIM_PORT:-50064}
    command: [/usr/local/bin/ilot-sim, --scenario, "${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}",
              --listen, "127.0.0.1:${ILOT_SIM_PORT:-50064}",
              --metrics-listen, "127.0.0.1:${ILOT_SIM_METRICS:-9464}"]
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: *health

  perception:
    <<: *ilot
    environment:
      ILOT_SERVICE: perception
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}
    command: [/usr/local/bin/perception, --scenario, "${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}",
              "--grid=${ILOT_GRID:--0.6,-0.7,-0.25,0.05,32,32,18}",
              --sim, "127.0.0.1:${ILOT_SIM_PORT:-50064}",
              --listen, "127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}",
              --metrics-listen, "127.0.0.1:${ILOT_PERCEPTION_METRICS:-9465}"]
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: *health

  cspace:
    <<: *ilot
    environment:
      ILOT_SERVICE: cspace
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_CSPACE_PORT:-50062}
    # Builds the cell's LUT into the volume the first time (kept across restarts), then serves.
    command:
      - /bin/sh
      - -c
      - >-
        lut=/var/lib/ilot/luts/${ILOT_LUT:-scara-table-2d-5cm.lut};
        [ -s "$$lut" ] || /usr/local/bin/ilotctl lut build
        --robot /opt/ilot/robots/${ILOT_PLANNING_ROBOT:-abb-irb910sc-2d.yaml}
        --grid=${ILOT_GRID:--0.6,-0.7,-0.25,0.05,32,32,18} --out "$$lut" || exit 1;
        exec /usr/local/bin/cspace --lut "$$lut"
        --scenario ${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}
        --perception 127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}
        --listen 127.0.0.1:${ILOT_CSPACE_PORT:-50062}
        --metrics-listen 127.0.0.1:${ILOT_CSPACE_METRICS:-9462}
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - luts:/var/lib/ilot/luts
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: *health

  planning:
    <<: *ilot
    environment:
      ILOT_SERVICE: planning
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_PLANNING_PORT:-50063}
    command: [/usr/local/bin/planning,
              --robot, "/opt/ilot/robots/${ILOT_PLANNING_ROBOT:-abb-irb910sc-2d.yaml}",
              --cspace, "127.0.0.1:${ILOT_CSPACE_PORT:-50062}",
              --perception, "127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}",
              --listen, "127.0.0.1:${ILOT_PLANNING_PORT:-50063}",
              --metrics-listen, "127.0.0.1:${ILOT_PLANNING_METRICS:-9463}"]
    volumes:
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: *health

  safety-monitor:
    <<: *ilot
    environment:
      ILOT_SERVICE: safety-monitor
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_SAFETY_PORT:-50066}
    command: [/usr/local/bin/safety-monitor,
              --scenario, "${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}",
              --robot, "/opt/ilot/robots/${ILOT_PLANNING_ROBOT:-abb-irb910sc-2d.yaml}",
              "--grid=${ILOT_GRID:--0.6,-0.7,-0.25,0.05,32,32,18}",
              --perception, "127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}",
              --cspace, "127.0.0.1:${ILOT_CSPACE_PORT:-50062}",
              --planning, "127.0.0.1:${ILOT_PLANNING_PORT:-50063}",
              --controller, "127.0.0.1:${ILOT_SIM_PORT:-50064}",
              --listen, "127.0.0.1:${ILOT_SAFETY_PORT:-50066}",
              --metrics-listen, "127.0.0.1:${ILOT_SAFETY_METRICS:-9466}"]
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck: *health
