#!/usr/bin/env bash
# Property-based API tests (schemathesis, from PyPI) against a live server started here: a
# free loopback port, a temporary SQLite database, a small model trained from the synthetic
# history in examples/. The server is killed at the end, pass or fail. Called by .ci/run.
#   scripts/schemathesis.sh            # BIN=target/debug/routelore, MAX_EXAMPLES=20
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/service.sh
version=4.32.5
bin=${BIN:-target/debug/routelore}
max_examples=${MAX_EXAMPLES:-20}
venv=${SCHEMATHESIS_VENV:-$HOME/.cache/routelore/schemathesis-$version}
if [[ ! -x $venv/bin/schemathesis ]]; then
    echo "== installing schemathesis $version into $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q "schemathesis==$version"
fi

work=$(mktemp -d)
server=""
cleanup() {
    if [[ -n $server ]]; then kill "$server" 2>/dev/null; wait "$server" 2>/dev/null || true; fi
    rm -rf "$work"
}
trap cleanup EXIT
port=$(free_port)
base=http://127.0.0.1:$port
# Small limits keep generated requests cheap: short solves, small batches.
RUST_LOG=warn "$bin" serve --bind "127.0.0.1:$port" --database-url "sqlite://$work/st.db" \
    --default-time-budget-ms 20 --max-time-budget-ms 100 --max-batch-routes 20 \
    --max-stops 300 >"$work/server.log" 2>&1 &
server=$!
wait_healthy "$base" "$server" "$work/server.log"
echo "== a small model from examples/history-request.json"
small_model "$base"
curl -fsS "$base/readyz" >/dev/null || { echo "server not ready after training" >&2; exit 1; }

echo "== schemathesis $version: $max_examples examples per operation against $base"
status=0
# SCHEMA=FILE tests against a local copy of the spec instead of the served one.
"$venv/bin/schemathesis" run "${SCHEMA:-$base/openapi.yaml}" --url "$base" \
    --max-examples "$max_examples" --seed 1 --workers 1 --no-color \
    --request-timeout 30 --checks all \
    --exclude-checks use_after_free \
    --report junit --report-dir "$work/report" || status=$?
if [[ $status -ne 0 ]]; then
    echo "== server log (last 40 lines)"; tail -n 40 "$work/server.log"
fi
exit "$status"
