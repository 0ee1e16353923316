# Two routelore replicas behind nginx over one PostgreSQL, with OSRM for road travel times:
#   docker compose up --build        (or podman-compose)
#   scripts/ops/smoke.sh http://127.0.0.1:8080      (through the balancer)
# See the README's "Replicas" section: what the replicas share, what happens when one dies.
# OSRM serves the graph prepared once from an extract in deploy/osrm/ (README "Road
# networks", docs/road-networks.md "Deployment"):
#   cp my-region.osm.pbf deploy/osrm/region.osm.pbf
#   docker compose --profile prepare run --rm osrm-prepare
# Without a prepared graph osrm-routed exits and is restarted; the replicas answer meanwhile
# with great-circle times and say so in a warning. scripts/ci/compose_osrm.py (run by .ci/run)
# checks this file's OSRM wiring.
x-routelore: &routelore
  build:
    context: .
    args:
      RUST_IMAGE: ${RUST_IMAGE:-rust:1.95-slim-bookworm}
      RUNTIME_IMAGE: ${RUNTIME_IMAGE:-debian:bookworm-slim}
  image: routelore:latest
  depends_on:
    db:
      condition: service_healthy
  restart: unless-stopped
  stop_grace_period: 40s

x-routelore-env: &routelore-env
  ROUTELORE_BIND: 0.0.0.0:8080
  ROUTELORE_DATABASE_URL: postgres://routelore:routelore@db:5432/routelore
  # The osrm service below; the two limits are osrm-routed's own (its defaults).
  ROUTELORE_OSRM_URL: http://osrm:5000
  ROUTELORE_OSRM_MAX_TABLE_SIZE: "100"
  ROUTELORE_OSRM_MAX_VIAROUTE_SIZE: "500"
  ROUTELORE_MAX_CONCURRENT_SOLVES: ${ROUTELORE_MAX_CONCURRENT_SOLVES:-2}
  RUST_LOG: ${RUST_LOG:-info}

services:
  db:
    image: postgres:16-bookworm
    environment:
      POSTGRES_USER: routelore
      POSTGRES_PASSWORD: routelore
      POSTGRES_DB: routelore
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "routelore", "-d", "routelore"]
      interval: 5s
      timeout: 3s
      retries: 10

  # The road-routing engine: one graph, MLD (partitioned and customized by osrm-prepare),
  # read-only. One version for both services: a graph is read only by the release that
  # wrote it. Not published on the host: only the replicas ask it.
  osrm:
    image: &osrm-image osrm/osrm-backend:v5.27.1
    command: ["osrm-routed", "--algorithm", "mld", "--port", "5000",
              "--max-table-size", "100", "--max-viaroute-size", "500", "/data/region.osrm"]
    volumes:
      - ./deploy/osrm:/data:ro
    restart: unless-stopped

  # The one-time preparation (again after a new extract): extract with the car profile the
  # image ships, partition, customize; writes deploy/osrm/region.osrm*. Only with
  # `--profile prepare`, so `docker compose up` does not run it.
  osrm-prepare:
    image: *osrm-image
    profiles: [prepare]
    command: ["sh", "-c", "osrm-extract -p /opt/car.lua /data/region.osm.pbf && osrm-partition /data/region.osrm && osrm-customize /data/region.osrm"]
    volumes:
      - ./deploy/osrm:/data

  routelore-a:
    <<: *routelore
    environment:
      <<: *routelore-env
      # Stable lease owner ids: a replica restarted after a crash takes its own
      # interrupted training work back at once.
      ROUTELORE_REPLICA_ID: routelore-a

  routelore-b:
    <<: *routelore
    environment:
      <<: *routelore-env
      ROUTELORE_REPLICA_ID: routelore-b

  balancer:
    image: nginx:1.27-bookworm
    volumes:
      - ./deploy/nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on:
      routelore-a:
        condition: service_healthy
      routelore-b:
        condition: service_healthy
    ports:
      - "8080:8080"

volumes:
  pgdata:
