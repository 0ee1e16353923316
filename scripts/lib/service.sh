# Shell helpers shared by the scripts that start a routelore server (source this file).

# A free loopback port.
free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# wait_healthy BASE_URL PID LOG: waits up to 30 s for GET /healthz; shows LOG if PID dies.
wait_healthy() {
    local i
    for i in $(seq 150); do
        curl -fsS "$1/healthz" >/dev/null 2>&1 && return 0
        kill -0 "$2" 2>/dev/null || { echo "server exited:" >&2; cat "$3" >&2; return 1; }
        sleep 0.2
    done
    echo "server not healthy after 30 s" >&2
    cat "$3" >&2
    return 1
}

# wait_job BASE_URL JOB_ID: polls GET /train/{id} until the job ends; fails unless it succeeded.
wait_job() {
    local status
    while :; do
        status=$(curl -fsS "$1/train/$2" | jq -r .status)
        case $status in
            succeeded) return 0 ;;
            failed | cancelled) curl -sS "$1/train/$2" >&2; echo >&2; return 1 ;;
        esac
        sleep 0.5
    done
}

# start_job BASE_URL BODY: POST /train, prints the job id.
start_job() {
    curl -fsS -H 'content-type: application/json' -d "$2" "$1/train" | jq -r .job_id
}

# small_model BASE_URL: stores examples/history-request.json (synthetic station DSY1) and
# trains and activates a model from it with a small iteration budget (seconds).
small_model() {
    curl -fsS -H 'content-type: application/json' --data-binary @examples/history-request.json \
        "$1/history" | jq -c '{stored, unchanged, rejected: (.rejected | length)}'
    local job
    job=$(start_job "$1" '{"activate": "always", "params": {"budget": {"iterations": 50}}}')
    wait_job "$1" "$job"
    curl -fsS "$1/train/$job" | jq -c '{status, model_version}'
}

# start_server BIN WORK [SERVE_FLAGS...]: `BIN serve` on a free loopback port with a fresh
# SQLite database in WORK, its log in WORK/server.log; sets `base` (its URL) and `server`
# (its pid) and waits for /healthz. The caller's EXIT trap calls stop_server.
start_server() {
    local bin=$1 work=$2 port
    shift 2
    port=$(free_port)
    base=http://127.0.0.1:$port
    RUST_LOG=warn "$bin" serve --bind "127.0.0.1:$port" --database-url "sqlite://$work/server.db" \
        "$@" >"$work/server.log" 2>&1 &
    server=$!
    wait_healthy "$base" "$server" "$work/server.log"
}

# stop_server: ends the server start_server started (if it did), pass or fail.
stop_server() {
    if [[ -n ${server:-} ]]; then
        kill "$server" 2>/dev/null
        wait "$server" 2>/dev/null || true
    fi
}
