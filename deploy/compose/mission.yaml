# The MES-facing part of the cell, added to compose.yaml with a second -f:
#   podman-compose -f deploy/compose/compose.yaml -f deploy/compose/mission.yaml up -d
# mission: the mission service (services/mission); its SQLite database is on the named volume
# mission-db, so a restarted or re-created container finds every mission (and a mission it was
# running goes on: services/mission/README.md, restart rule).
# plc-gateway: ilot-plc-gateway (clients/plc_gateway), Modbus TCP for the cell's PLC on
# 127.0.0.1:${ILOT_PLC_MODBUS_PORT:-1502}, a client of the mission service (role plc); its health
# check reads its Modbus heartbeat (ilot-healthcheck, mbpoll). It has no gRPC server and no
# /metrics: the mission service's ilot_rpc_total{method=~".*Mission.*"} counts its calls.
version: "3"

volumes:
  mission-db: {}

services:
  mission:
    image: ${ILOT_IMAGE:-localhost/ilot:latest}
    network_mode: host
    restart: unless-stopped
    stop_grace_period: 30s
    user: "10001:10001"
    read_only: true
    environment:
      ILOT_SERVICE: mission
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_MISSION_PORT:-50067}
    command: [/usr/local/bin/mission, --db, /var/lib/ilot/mission/missions.db,
              --scenario, "${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}",
              --robot, "/opt/ilot/robots/${ILOT_PLANNING_ROBOT:-abb-irb910sc-2d.yaml}",
              --planning, "127.0.0.1:${ILOT_PLANNING_PORT:-50063}",
              --controller, "127.0.0.1:${ILOT_SIM_PORT:-50064}",
              --cspace, "127.0.0.1:${ILOT_CSPACE_PORT:-50062}",
              --safety, "127.0.0.1:${ILOT_SAFETY_PORT:-50066}",
              --perception, "127.0.0.1:${ILOT_PERCEPTION_PORT:-50065}",
              --listen, "127.0.0.1:${ILOT_MISSION_PORT:-50067}",
              --metrics-listen, "127.0.0.1:${ILOT_MISSION_METRICS:-9467}"]
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - mission-db:/var/lib/ilot/mission
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck:
      test: ["CMD", "/usr/local/bin/ilot-healthcheck"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s

  plc-gateway:
    image: ${ILOT_IMAGE:-localhost/ilot:latest}
    network_mode: host
    restart: unless-stopped
    stop_grace_period: 10s
    user: "10001:10001"
    read_only: true
    environment:
      ILOT_SERVICE: plc-gateway
      ILOT_HEALTH_ADDR: 127.0.0.1:${ILOT_PLC_MODBUS_PORT:-1502}
    command: [/usr/local/bin/ilot-plc-gateway,
              --scenario, "${ILOT_SCENARIO:-/opt/ilot/scenarios/scara-table.yaml}",
              --mission, "127.0.0.1:${ILOT_MISSION_PORT:-50067}",
              --listen-modbus, "127.0.0.1:${ILOT_PLC_MODBUS_PORT:-1502}",
              --gateway-id, "${ILOT_PLC_GATEWAY_ID:-plc-gateway}"]
    volumes:
      - ${ILOT_CELL_HOST_DIR:-../../scenarios}:/etc/ilot/cell:ro
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck:
      test: ["CMD", "/usr/local/bin/ilot-healthcheck"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s
