# The mission service (services/mission, planned: it lands with its own issue), added to the cell
# once its binary is in the image:
#   podman-compose -f deploy/compose/compose.yaml -f deploy/compose/mission.yaml up -d
# Its SQLite database is on the named volume mission-db: a restarted container finds every mission.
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
      - mission-db:/var/lib/ilot/mission
      - ${ILOT_TLS_HOST_DIR:-./certs}:/etc/ilot/tls:ro
    healthcheck:
      test: ["CMD", "/usr/local/bin/ilot-healthcheck"]
      interval: 10s
      timeout: 5s
      retries: 3
      start_period: 30s
