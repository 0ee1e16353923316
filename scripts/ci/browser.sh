#!/usr/bin/env bash
# The web page in a real browser: installs Debian's Chromium and Playwright for Python if
# missing (scripts/ci/browser-deps.sh), starts the binary on a free port with a fresh SQLite
# database and the demo station's trained model (`serve --demo`), and runs
# scripts/ci/browser_test.py against it. Screenshots go to target/browser/. Called by .ci/run.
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
    rm -rf "$work"
}
trap cleanup EXIT
start_server "$bin" "$work" --demo
# --demo trains before the server is ready: wait for its model.
for _ in $(seq 300); do
    curl -fsS "$base/readyz" >/dev/null 2>&1 && break
    sleep 0.2
done
curl -fsS "$base/readyz" >/dev/null || { echo "server not ready" >&2; tail -n 40 "$work/server.log" >&2; exit 1; }

mkdir -p target/browser
status=0
python3 scripts/ci/browser_test.py --base "$base" --chromium "${CHROMIUM:-/usr/bin/chromium}" \
    --screenshots target/browser || status=$?
if [[ $status -ne 0 ]]; then
    echo "== server log (last 40 lines)"; tail -n 40 "$work/server.log"
fi
echo "browser step: $(( $(date +%s) - started )) s (install check, server start, test)"
exit "$status"
