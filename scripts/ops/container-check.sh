#!/usr/bin/env bash
# Build the container image the way this machine can (podman, chroot isolation, local base
# images), then run its own binary from the exported image filesystem in a chroot (podman run
# does not work here): `routelore serve` on a free port with a fresh SQLite database,
# check GET /healthz and the image's HEALTHCHECK command, train a small model over the
# API from examples/history-request.json, and POST /route examples/route-request.json; stop and clean up.
# Needs root. Slow: the build compiles the crate inside the image (10+ minutes on 2 busy cores).
#   scripts/ops/container-check.sh            # build + check
#   SKIP_BUILD=1 scripts/ops/container-check.sh   # check an already built localhost/routelore
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/lib/service.sh
image=${IMAGE:-localhost/routelore}
rust_base=localhost/rust:1.95-slim-bookworm
runtime_base=localhost/debian:bookworm-slim
request=examples/route-request.json

log() { printf '== %s\n' "$*"; }

if ! podman image exists "$rust_base" || ! podman image exists "$runtime_base"; then
    log "making the local base images (../shared/tools/container-bases.sh)"
    ../shared/tools/container-bases.sh
fi

if [[ -z ${SKIP_BUILD:-} ]]; then
    log "podman build $image"
    start=$SECONDS
    podman build --isolation chroot \
        ${SSL_CERT_FILE:+--volume "$SSL_CERT_FILE:/etc/ssl/certs/ca-certificates.crt:ro"} \
        --build-arg RUST_IMAGE="$rust_base" \
        --build-arg RUNTIME_IMAGE="$runtime_base" \
        -t "$image" . 2>&1 | grep -E '^(STEP|COMMIT|Successfully|Error|error)' || true
    podman image exists "$image" || { echo "build failed" >&2; exit 1; }
    log "built in $((SECONDS - start)) s"
fi
podman image inspect "$image" --format \
    'image {{.Id}}: user={{.Config.User}} workdir={{.Config.WorkingDir}} exposed={{.Config.ExposedPorts}} volumes={{.Config.Volumes}}'
podman images --format '{{.Repository}}:{{.Tag}} {{.Size}}' "$image"

work=$(mktemp -d)
container=""
server=""
cleanup() {
    [[ -n $server ]] && kill "$server" 2>/dev/null && wait "$server" 2>/dev/null
    [[ -n $container ]] && podman rm "$container" >/dev/null 2>&1
    rm -rf "$work"
}
trap cleanup EXIT

log "exporting the image filesystem"
container=$(podman create "$image")
mkdir "$work/fs"
podman export "$container" | tar -C "$work/fs" -x
du -sh "$work/fs" | awk '{print "filesystem " $1}'
# The image's own user owns its data directory; the chroot runs the server as that user.
uid=$(awk -F: '$1 == "routelore" {print $3}' "$work/fs/etc/passwd")
[[ -n $uid ]] || { echo "no routelore user in the image" >&2; exit 1; }
mkdir -p "$work/fs/var/lib/routelore" "$work/fs/tmp" "$work/fs/dev"
touch "$work/fs/dev/null" "$work/fs/dev/urandom"
mount --bind /dev/null "$work/fs/dev/null"
mount --bind /dev/urandom "$work/fs/dev/urandom"
umount_dev() { umount "$work/fs/dev/null" "$work/fs/dev/urandom" 2>/dev/null || true; }
trap 'umount_dev; cleanup' EXIT
chown -R "$uid:$uid" "$work/fs/var/lib/routelore"
chroot "$work/fs" /usr/local/bin/routelore --version

port=$(free_port)
log "chroot: routelore serve on 127.0.0.1:$port (user $uid, fresh SQLite)"
chroot --userspec="$uid:$uid" "$work/fs" /usr/bin/env -i HOME=/var/lib/routelore \
    ROUTELORE_BIND="127.0.0.1:$port" \
    ROUTELORE_DATABASE_URL=sqlite:///var/lib/routelore/routelore.db \
    RUST_LOG=warn \
    /usr/local/bin/routelore serve >"$work/server.log" 2>&1 &
server=$!

base="http://127.0.0.1:$port"
wait_healthy "$base" "$server" "$work/server.log"
log "GET /healthz"
curl -fsS "$base/healthz"; echo
log "HEALTHCHECK command (routelore healthcheck inside the chroot)"
chroot --userspec="$uid:$uid" "$work/fs" /usr/local/bin/routelore healthcheck --url "$base/healthz" \
    && echo "healthcheck exit 0"
log "a small model: POST /history (examples/history-request.json), POST /train"
small_model "$base"
log "GET /readyz"
curl -fsS "$base/readyz"; echo
log "POST /route ($request)"
curl -fsS -H 'content-type: application/json' --data-binary @"$request" "$base/route" \
    | python3 -c 'import json, sys; r = json.load(sys.stdin); print(json.dumps({k: r[k] for k in ("method", "model_version", "solve_ms", "total_travel_time_s", "transitions", "warnings")})); print("sequence:", len(r["sequence"]), "ids, starting", r["sequence"][:3])'
log "stopping the server (SIGTERM)"
kill -TERM "$server"
wait "$server" && echo "server exited 0" || echo "server exited $?"
server=""
log "files written by the server in its volume"
ls -l "$work/fs/var/lib/routelore"
log "container check passed"
