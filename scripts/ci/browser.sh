#!/usr/bin/env bash
# The web page in a real browser: installs Debian's Chromium and Playwright for Python if
# missing (scripts/ci/browser-deps.sh), starts the binary on a free port with a fresh SQLite
# database and the demo station's trained model (`serve --demo`), and runs
# scripts/ci/browser_test.py against it; then the same with OSRM on the test street grid
# (scripts/ci/osrm.sh start, stopped by PID at the end), for the road path drawn on the map
# (browser_test.py --road). Screenshots go to target/browser/. Called by .ci/run.
#   scripts/ci/browser.sh            # BIN=target/debug/routelore
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/lib/service.sh
bin=${BIN:-target/debug/routelore}
started=$(date +%s)
bash scripts/ci/browser-deps.sh

work=$(mktemp -d)
cleanup() {
    stop_server
    scripts/ci/osrm.sh stop
    rm -rf "$work"
}
trap cleanup EXIT
# serve_demo DIR [FLAGS...]: `serve --demo` on a fresh database in DIR, ready.
serve_demo() {
    local dir=$1
    shift
    mkdir -p "$dir"
    start_server "$bin" "$dir" --demo "$@"
    # --demo trains before the server is ready: wait for its model.
    for _ in $(seq 300); do
        curl -fsS "$base/readyz" >/dev/null 2>&1 && break
        sleep 0.2
    done
    curl -fsS "$base/readyz" >/dev/null || { echo "server not ready" >&2; tail -n 40 "$dir/server.log" >&2; exit 1; }
}

mkdir -p target/browser
status=0
serve_demo "$work/plain"
python3 scripts/ci/browser_test.py --base "$base" --chromium "${CHROMIUM:-/usr/bin/chromium}" \
    --screenshots target/browser || status=$?
if [[ $status -ne 0 ]]; then
    echo "== server log (last 40 lines)"; tail -n 40 "$work/plain/server.log"
fi
stop_server
server=

# The road path: the same page on a server with an engine (the grid's; the demo model
# routes a grid route as a station it never saw).
if [[ $status -eq 0 ]]; then
    if osrm_url=$(scripts/ci/osrm.sh start 2>"$work/osrm.err" | tail -n 1); then
        serve_demo "$work/roads" --osrm-url "$osrm_url"
        python3 scripts/ci/browser_test.py --base "$base" --chromium "${CHROMIUM:-/usr/bin/chromium}" \
            --screenshots target/browser --road || status=$?
        if [[ $status -ne 0 ]]; then
            echo "== server log (last 40 lines)"; tail -n 40 "$work/roads/server.log"
        fi
    elif [[ ${ROUTELORE_REQUIRE_OSRM:-} == 1 ]]; then
        echo "no OSRM for the road-path check:" >&2; cat "$work/osrm.err" >&2; status=1
    else
        echo "road path check SKIPPED (no OSRM: $(tail -n 1 "$work/osrm.err"))"
    fi
fi
echo "browser step: $(( $(date +%s) - started )) s (install check, server start, test)"
exit "$status"
