#!/usr/bin/env bash
# Load benchmark of the HTTP service on real LMRRC routes (loopback only, bounded runs):
#   1. POST /route, 4 concurrent clients (wrk -t2 -c4), DURATION_S seconds (default 60),
#      cycling through 100 real routes of 100 to 220 stops with their travel times;
#   2. one POST /routes batch of those 100 routes;
#   3. POST /route again, 4 clients, while a training job runs (DURING_S, default 30 s).
# The model: the real history of DLA3, DSE2 and DBO1 posted to /history, trained with POST
# /train (a small iteration budget so that setup takes a minute or two, activate: always).
# Prints the load average next to every figure: the machine is shared.
#   cargo build --release && scripts/bench/bench-service.sh
#   SERVER_ARGS="--default-time-budget-ms 40" scripts/bench/bench-service.sh   # another budget
set -euo pipefail
cd "$(dirname "$0")/../.."
for tool in wrk jq curl python3; do
    command -v "$tool" >/dev/null || { echo "bench-service: $tool is missing (Debian: apt-get install $tool)" >&2; exit 1; }
done
source scripts/lib/service.sh
bin=${BIN:-target/release/routelore}
data=../shared/data/lmrrc
duration=${DURATION_S:-60}
during=${DURING_S:-30}
stations=DLA3,DSE2,DBO1
work=$(mktemp -d)
server=""
cleanup() {
    local status=$?
    # The server's own exit status (e.g. killed) is not the benchmark's.
    if [[ -n $server ]] && kill "$server" 2>/dev/null; then wait "$server" 2>/dev/null || true; fi
    rm -rf "$work"
    exit "$status"
}
trap cleanup EXIT
load() { awk '{print "load average " $1 " " $2 " " $3}' /proc/loadavg; }

echo "== request bodies from $data"
python3 scripts/tools/make_route_requests.py "$data" "$work/bodies" --min-stops 100 --max-stops 220 \
    --stations "$stations" --limit 100 --batch 100 --score-routes 0
# History in chunks: with travel times a route is ~0.5 MB of JSON, the body limit 64 MB.
python3 - "$data" "$work/history" "$stations" <<'PY'
import gzip, json, os, sys
data, out, stations = sys.argv[1], sys.argv[2], set(sys.argv[3].split(","))
routes = json.load(open(os.path.join(data, "route_data.json")))
actual = json.load(open(os.path.join(data, "actual_sequences.json")))
with gzip.open(os.path.join(data, "travel_times.json.gz"), "rt") as f:
    travel = json.load(f)
ids = sorted(r for r in routes if routes[r]["station_code"] in stations and r in actual)
os.makedirs(out)
for i in range(0, len(ids), 40):
    chunk = ids[i:i + 40]
    with open(os.path.join(out, f"history-{i // 40:03d}.json"), "w") as f:
        json.dump({"route_data": {r: routes[r] for r in chunk},
                   "actual_sequences": {r: actual[r] for r in chunk},
                   "travel_times": {r: travel[r] for r in chunk if r in travel}}, f)
print(f"{len(ids)} history routes in {(len(ids) + 39) // 40} chunks")
PY

port=$(free_port)
base=http://127.0.0.1:$port
echo "== $bin serve on $base ${SERVER_ARGS:-}"
# shellcheck disable=SC2086
RUST_LOG=warn "$bin" serve --bind "127.0.0.1:$port" --database-url "sqlite://$work/bench.db" \
    ${SERVER_ARGS:-} >"$work/server.log" 2>&1 &
server=$!
wait_healthy "$base" "$server" "$work/server.log"

post() { curl -fsS -H 'content-type: application/json' --data-binary "@$2" "$base$1"; }

echo "== history and a model"
start=$SECONDS
for f in "$work"/history/*.json; do post /history "$f" | jq -c '{stored, unchanged, rejected: (.rejected | length)}'; done
default_params='{"budget": {"iterations": 100}}'
params=${SETUP_PARAMS:-$default_params}
job=$(start_job "$base" "{\"stations\": [\"DLA3\", \"DSE2\", \"DBO1\"], \"activate\": \"always\", \"params\": $params}")
wait_job "$base" "$job"
curl -fsS "$base/train/$job" | jq -c '{status, model_version, metrics}'
echo "setup took $((SECONDS - start)) s"

run_wrk() { # LABEL SECONDS
    echo "== $1: wrk -t2 -c4 -d${2}s --latency (POST /route, 100 bodies); $(load)"
    BODIES_DIR="$work/bodies" wrk -t2 -c4 -d"${2}s" --timeout 10s --latency \
        -s scripts/bench/route.lua "$base" | grep -E 'RESULT|Non-2xx|Socket errors' || true
    echo "   after: $(load)"
}

run_wrk "POST /route, 4 clients" "$duration"

echo "== POST /routes, one batch of 100 routes; $(load)"
curl -fsS -o "$work/batch.json" -w 'HTTP %{http_code} in %{time_total} s\n' \
    -H 'content-type: application/json' --data-binary "@$work/bodies/routes-batch.json" "$base/routes"
jq -c '{routes: (.results | length), errors: ([.results[] | select(.error)] | length)}' "$work/batch.json"

echo "== training job in the background (default parameters, activate: never)"
job=$(start_job "$base" '{"stations": ["DLA3", "DSE2", "DBO1"], "activate": "never"}')
sleep 2
curl -fsS "$base/train/$job" | jq -c '{status, progress}'
run_wrk "POST /route, 4 clients, while training" "$during"
curl -fsS "$base/train/$job" | jq -c '{status, progress}'
# Stop the job if it still runs. It may have finished within the window: DELETE on an ended
# job is 409 (nothing to cancel), the end this script used to report as a curl error.
code=$(curl -sS -o "$work/cancel.json" -w '%{http_code}' -X DELETE "$base/train/$job")
case $code in
    200 | 202) echo "== training job cancelled (still running after the window)" ;;
    409) echo "== training job had ended within the window" ;;
    *) echo "DELETE /train/$job: HTTP $code" >&2; cat "$work/cancel.json" >&2; exit 1 ;;
esac
status=$(curl -fsS "$base/train/$job" | jq -r .status)
if [[ $status == failed ]]; then
    echo "the training job failed: the 'while training' figures are not under training" >&2
    curl -fsS "$base/train/$job" >&2
    exit 1
fi
