# Two routelore replicas behind nginx over one PostgreSQL:
#   docker compose up --build        (or podman-compose)
#   scripts/ops/smoke.sh http://127.0.0.1:8080      (through the balancer)
# See the README's "Replicas" section: what the replicas share, what happens when one dies.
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
