#!/usr/bin/env bash
# Clients as an integrator generates them from openapi.yaml: a Python client
# (openapi-python-client, PyPI) and TypeScript types (openapi-typescript, npm). Each
# generator's output is printed, and anything beyond its progress lines (a warning, a
# schema it could not process) fails the step; scripts/ci/clients_complete.py checks that no
# schema was dropped silently, `tsc --strict` that the types compile, and
# scripts/ci/clients_smoke.py calls every operation through the generated Python client against
# a live server (free loopback port, temporary SQLite database). The tools are installed on
# first use, pinned, into target/clients/tools; the clients are generated into
# target/clients/ (not committed). Called by .ci/run.
#   scripts/ci/clients.sh            # BIN=target/debug/routelore
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/lib/service.sh
bin=${BIN:-target/debug/routelore}
opc_version=0.29.1
ruff_version=0.14.14
ts_version=7.13.0
tsc_version=5.9.3
started=$(date +%s)
out=target/clients
tools=$(realpath -m "${CLIENTS_TOOLS:-$out/tools}")

venv=$tools/python-$opc_version
if [[ ! -x $venv/bin/openapi-python-client ]]; then
    echo "== installing openapi-python-client $opc_version into $venv"
    python3 -m venv "$venv"
    # ruff: the generator formats its output with it (and warns when it is missing).
    "$venv/bin/pip" install -q --disable-pip-version-check "openapi-python-client==$opc_version" \
        "ruff==$ruff_version" "pyyaml==6.0.*"
fi
node=$tools/node-$ts_version
if [[ ! -x $node/node_modules/.bin/openapi-typescript ]]; then
    echo "== installing openapi-typescript $ts_version and typescript $tsc_version into $node"
    mkdir -p "$node"
    npm install --prefix "$node" --no-audit --no-fund --silent \
        "openapi-typescript@$ts_version" "typescript@$tsc_version"
fi

# only_progress LOG PATTERN: fails unless every line of LOG matches PATTERN.
only_progress() {
    if grep -Evq "$2" "$1"; then
        echo "the generator said more than its progress lines (above): failing" >&2
        return 1
    fi
}

rm -rf "$out/python" "$out/ts"
mkdir -p "$out/python" "$out/ts"
echo "== openapi-python-client $opc_version generate (Python client)"
PATH="$venv/bin:$PATH" "$venv/bin/openapi-python-client" generate --path openapi.yaml \
    --config scripts/ci/openapi-python-client.yaml --meta none --fail-on-warning \
    --output-path "$out/python/routelore_client" 2>&1 | tee "$out/python.log"
only_progress "$out/python.log" '^Generating '

echo "== openapi-typescript $ts_version (TypeScript types)"
"$node/node_modules/.bin/openapi-typescript" openapi.yaml -o "$out/ts/api.d.ts" 2>&1 |
    tee "$out/typescript.log"
only_progress "$out/typescript.log" '^(✨ openapi-typescript |🚀 openapi\.yaml → )'
"$node/node_modules/.bin/tsc" --noEmit --strict "$out/ts/api.d.ts"

echo "== scripts/ci/clients_complete.py (no schema dropped)"
"$venv/bin/python" scripts/ci/clients_complete.py --spec openapi.yaml \
    --python "$out/python/routelore_client" --typescript "$out/ts/api.d.ts"

work=$(mktemp -d)
cleanup() {
    stop_server
    rm -rf "$work"
}
trap cleanup EXIT
start_server "$bin" "$work"
echo "== scripts/ci/clients_smoke.py: every operation through the Python client against $base"
status=0
"$venv/bin/python" scripts/ci/clients_smoke.py --base "$base" --client "$out/python" || status=$?
if [[ $status -ne 0 ]]; then
    echo "== server log (last 40 lines)"; tail -n 40 "$work/server.log"
fi
echo "clients step: $(( $(date +%s) - started )) s (install check, generation, checks, smoke test)"
exit "$status"
