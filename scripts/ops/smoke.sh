#!/usr/bin/env bash
# Smoke test a running routelore server with curl, the way a person would try it:
#   routelore serve &            (or: routelore serve --demo &)
#   scripts/ops/smoke.sh [BASE_URL]  (default http://127.0.0.1:8080; or ROUTELORE_URL)
# Stores the synthetic history in examples/history-request.json (station DSY1), trains and
# activates a model from it, routes examples/route-request.json with it, and touches every
# other endpoint once. Fails loudly (non-zero exit, the response shown) on any non-2xx.
# Request files are under examples/; the history is synthetic (`routelore synth`).
set -euo pipefail
cd "$(dirname "$0")/../.."
base=${1:-${ROUTELORE_URL:-http://127.0.0.1:8080}}
base=${base%/}
timeout_s=${SMOKE_TRAIN_TIMEOUT_S:-300}
out=$(mktemp)
trap 'rm -f "$out"' EXIT

# call METHOD PATH [BODY_FILE] -- prints the body; dies on a non-2xx status.
call() {
    local method=$1 path=$2 body=${3:-}
    local args=(-sS -o "$out" -w '%{http_code}' -X "$method" "$base$path")
    [[ -n $body ]] && args+=(-H 'content-type: application/json' --data-binary "@$body")
    local status
    status=$(curl "${args[@]}") || { echo "FAIL $method $path: curl could not connect to $base" >&2; exit 1; }
    if [[ $status != 2?? ]]; then
        echo "FAIL $method $path -> HTTP $status" >&2
        cat "$out" >&2; echo >&2
        exit 1
    fi
    [[ -n ${quiet:-} ]] || echo "ok   $method $path -> $status" >&2
    cat "$out"
}

# show JQ_FILTER: a short summary of the last response.
show() { jq -c "$1" "$out"; }

call GET /healthz >/dev/null
# Not ready is fine before the first model: show the status without failing.
echo "     GET /readyz before training -> $(curl -sS -o /dev/null -w '%{http_code}' "$base/readyz")" >&2
call GET /openapi.yaml >/dev/null

call POST /history examples/history-request.json >/dev/null
show '{stored, unchanged, rejected: (.rejected | length)}'
call GET /history/stats >/dev/null
show .

call POST /train examples/train-request.json >/dev/null
job=$(jq -r .job_id "$out")
echo "     training job $job" >&2
deadline=$((SECONDS + timeout_s))
last=""
while :; do
    quiet=1 call GET "/train/$job" >/dev/null
    status=$(jq -r .status "$out")
    [[ $status != "$last" ]] && { echo "     job $status: $(jq -c .progress "$out")" >&2; last=$status; }
    case $status in
        succeeded) show '{status, model_version, metrics}'; version=$(jq -r .model_version "$out"); break ;;
        failed | cancelled) echo "FAIL training job $job ended $status:" >&2; cat "$out" >&2; exit 1 ;;
    esac
    ((SECONDS < deadline)) || { echo "FAIL training job $job still $status after ${timeout_s}s" >&2; exit 1; }
    sleep 1
done

call GET /models >/dev/null
show '[.models[]? // .[]? | {version, active}]'
call GET "/models/$version" >/dev/null
call POST "/models/$version/activate" >/dev/null
call GET /readyz >/dev/null

call POST /route examples/route-request.json >/dev/null
show '{method, model_version, solve_ms, total_travel_time_s, transitions, stops: (.sequence | length), warnings}'
call POST /routes examples/routes-request.json >/dev/null
show '[.results[] | if .route then {stops: (.route.sequence | length), solve_ms: .route.solve_ms} else {error: .error.detail} end]'
if jq -e '[.results[] | select(.error)] | length > 0' "$out" >/dev/null; then
    echo "FAIL POST /routes: an entry failed" >&2; exit 1
fi
call POST /score examples/score-request.json >/dev/null
show .
call GET /metrics >/dev/null
grep -q '^routelore_' "$out" || { echo "FAIL GET /metrics: no routelore_ series" >&2; exit 1; }
awk '/^routelore_/ && n++ < 8' "$out"
echo "smoke test passed against $base" >&2
