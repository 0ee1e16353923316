# routelore against PostgreSQL:  docker compose up --build   (or podman-compose)
# then:  curl -s localhost:8080/healthz ; see the README's "Deployment" section.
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

  routelore:
    build:
      context: .
      args:
        RUST_IMAGE: ${RUST_IMAGE:-rust:1.95-slim-bookworm}
        RUNTIME_IMAGE: ${RUNTIME_IMAGE:-debian:bookworm-slim}
    image: routelore:latest
    depends_on:
      db:
        condition: service_healthy
    environment:
      ROUTELORE_BIND: 0.0.0.0:8080
      ROUTELORE_DATABASE_URL: postgres://routelore:routelore@db:5432/routelore
      ROUTELORE_MAX_CONCURRENT_SOLVES: ${ROUTELORE_MAX_CONCURRENT_SOLVES:-2}
      RUST_LOG: ${RUST_LOG:-info}
    ports:
      - "8080:8080"
    stop_grace_period: 40s

volumes:
  pgdata:
