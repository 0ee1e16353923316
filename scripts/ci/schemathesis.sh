#!/usr/bin/env bash
# Property-based API tests (schemathesis, from PyPI) against a live server started here: a
# free loopback port, a temporary SQLite database, a small model trained from the synthetic
# history in examples/. The server is killed at the end, pass or fail. Called by .ci/run.
#   scripts/ci/schemathesis.sh            # BIN=target/debug/routelore, MAX_EXAMPLES=20, SEED=1
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/lib/service.sh
version=4.32.5
bin=${BIN:-target/debug/routelore}
max_examples=${MAX_EXAMPLES:-20}
venv=$(realpath -m "${SCHEMATHESIS_VENV:-$HOME/.cache/routelore/schemathesis-$version}")
if [[ ! -x $venv/bin/schemathesis ]]; then
    echo "== installing schemathesis $version into $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q "schemathesis==$version"
fi

work=$(mktemp -d)
cleanup() {
    stop_server
    rm -rf "$work"
}
trap cleanup EXIT
# Short solves keep generated requests cheap; the stop and batch limits stay the defaults
# that openapi.yaml's maxItems state.
start_server "$bin" "$work" --default-time-budget-ms 20 --max-time-budget-ms 100
echo "== a small model from examples/history-request.json"
small_model "$base"
curl -fsS "$base/readyz" >/dev/null || { echo "server not ready after training" >&2; exit 1; }

echo "== schemathesis $version: $max_examples examples per operation against $base"
status=0
# SCHEMA=FILE tests against a local copy of the spec instead of the served one.
schema=${SCHEMA:-$base/openapi.yaml}
[[ -f $schema ]] && schema=$(realpath "$schema")
hooks=$(realpath scripts/ci/schemathesis_hooks.py)
# Run in the temporary directory: schemathesis keeps a cache of past failures (replayed
# first) in ./.schemathesis, and every run here starts fresh. The hooks give positive
# cases the request rules JSON Schema cannot say (see the file).
(cd "$work" && SCHEMATHESIS_HOOKS=$hooks "$venv/bin/schemathesis" run "$schema" --url "$base" \
    --max-examples "$max_examples" --seed "${SEED:-1}" --workers 1 --no-color \
    --request-timeout 30 --checks all \
    --exclude-checks use_after_free \
    --report junit --report-dir "$work/report") || status=$?
if [[ $status -ne 0 ]]; then
    echo "== server log (last 40 lines)"; tail -n 40 "$work/server.log"
fi
exit "$status"
