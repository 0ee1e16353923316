# syntax=docker/dockerfile:1
# Multi-stage build: compile in the Rust image, run in a slim Debian image as a non-root user.
# The bases are build arguments so that a machine without a registry can name local images:
#   podman build --isolation chroot --build-arg RUST_IMAGE=localhost/rust:1.95-slim-bookworm \
#     --build-arg RUNTIME_IMAGE=localhost/debian:bookworm-slim -t localhost/routelore .
# (scripts/ops/container-check.sh does exactly that, then runs the image's binary).
ARG RUST_IMAGE=rust:1.95-slim-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

FROM ${RUST_IMAGE} AS build
WORKDIR /src
# Dependencies first, against placeholder sources, so that a source change rebuilds only
# the crate itself (the dependency layer stays cached).
COPY Cargo.toml Cargo.lock ./
RUN mkdir src \
    && echo 'fn main() {}' > src/main.rs \
    && touch src/lib.rs \
    && cargo build --release --locked --bin routelore \
    && rm -rf src
# The crate: its sources plus the files they include_str! (migrations, the OpenAPI spec, the
# web page). scripts/ci/container_inputs.py (in .ci/run) fails when an included file is missing here.
COPY src ./src
COPY migrations ./migrations
COPY web ./web
COPY openapi.yaml ./
# touch: COPY keeps the sources' old mtimes, which cargo would take for the placeholders'.
RUN touch src/main.rs src/lib.rs \
    && cargo build --release --locked --bin routelore \
    && install -m 0755 target/release/routelore /usr/local/bin/routelore

FROM ${RUNTIME_IMAGE}
RUN groupadd --system --gid 10001 routelore \
    && useradd --system --uid 10001 --gid routelore \
       --home-dir /var/lib/routelore --create-home --shell /usr/sbin/nologin routelore
COPY --from=build /usr/local/bin/routelore /usr/local/bin/routelore
USER routelore
WORKDIR /var/lib/routelore
# The SQLite database (the default) lives here; with PostgreSQL the volume stays empty.
VOLUME ["/var/lib/routelore"]
ENV ROUTELORE_BIND=0.0.0.0:8080 \
    ROUTELORE_DATABASE_URL=sqlite:///var/lib/routelore/routelore.db
EXPOSE 8080
# No curl in the slim image: the binary checks itself.
HEALTHCHECK --interval=10s --timeout=5s --start-period=15s --retries=3 \
    CMD ["/usr/local/bin/routelore", "healthcheck", "--url", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["/usr/local/bin/routelore"]
CMD ["serve"]
