#!/usr/bin/env bash
# OSRM for the tests and by hand (docs/road-networks.md): the pinned release from PyPI into
# target/osrm (ignored), a synthetic street grid built into an MLD graph, and osrm-routed
# started on a free loopback port and stopped by its PID.
#
#   scripts/ci/osrm.sh prepare      install (once) and build the grid graph (once); ~3 s
#   scripts/ci/osrm.sh start        osrm-routed on the grid; prints its URL (pid in target/osrm/run)
#   scripts/ci/osrm.sh stop         stops the osrm-routed `start` started
#   scripts/ci/osrm.sh graph        prints the grid graph's path (after prepare)
#
# The API tests (tests/api/helpers/osrm.rs) run `prepare` themselves when the graph is
# missing and start an osrm-routed of their own per test; .ci/run runs `prepare` first so
# a failed install shows as its own step.
set -euo pipefail
cd "$(dirname "$0")/../.."
# shellcheck source=../lib/service.sh
source scripts/lib/service.sh

# The release, and the wheel's digest as PyPI lists it: a different file fails the install.
OSRM_VERSION=26.10.0
OSRM_WHEEL=osrm_bindings-$OSRM_VERSION-cp312-abi3-manylinux_2_28_x86_64.whl
OSRM_SHA256=840d6f82812eb9f9e17c71eb9083dfa15f3be2bfec4965c32aefa48b00d3a951

ROOT=target/osrm
DIST=$ROOT/$OSRM_VERSION
BIN=$DIST/osrm/bin
PROFILE=$DIST/osrm/share/profiles/car.lua
GRID=$ROOT/grid
RUN=$ROOT/run

install() {
    [[ -x $BIN/osrm-routed ]] && return 0
    local tmp
    tmp=$(mktemp -d)
    # The wheel only (no Python package is installed): its executables are statically
    # linked and need no Python; the wheel is cp312-only, hence the explicit target.
    pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
        --platform manylinux_2_28_x86_64 -d "$tmp" "osrm-bindings==$OSRM_VERSION"
    echo "$OSRM_SHA256  $tmp/$OSRM_WHEEL" | sha256sum -c --quiet
    mkdir -p "$DIST"
    python3 -m zipfile -e "$tmp/$OSRM_WHEEL" "$tmp/unpacked"
    rm -rf "$DIST/osrm"
    mv "$tmp/unpacked/osrm" "$DIST/osrm"
    chmod +x "$BIN"/*
    rm -rf "$tmp"
}

# The grid is rebuilt when its generator or the release changes (the stamp names both).
build_grid() {
    local stamp
    stamp="$OSRM_VERSION $(sha256sum scripts/tools/osm_grid.py | cut -c1-16)"
    [[ -f $GRID/stamp && $(cat "$GRID/stamp") == "$stamp" ]] && return 0
    rm -rf "$GRID"
    mkdir -p "$GRID"
    python3 scripts/tools/osm_grid.py "$GRID/grid.osm"
    # --small-component-size 1: every connected piece counts as big, so a stop on the
    # grid's island road snaps to it (and gets `null` times) instead of to the grid 3 km
    # away; real extracts keep the default of 1,000.
    "$BIN/osrm-extract" -p "$PROFILE" -t 1 --small-component-size 1 "$GRID/grid.osm" >"$GRID/build.log" 2>&1
    "$BIN/osrm-partition" -t 1 --small-component-size 1 "$GRID/grid.osrm" >>"$GRID/build.log" 2>&1
    "$BIN/osrm-customize" -t 1 "$GRID/grid.osrm" >>"$GRID/build.log" 2>&1
    echo "$stamp" >"$GRID/stamp"
}

start() {
    local port pid
    port=$(free_port)
    mkdir -p "$RUN"
    # --max-table-size 1000: a 1,000-stop route in one request where the client is allowed
    # to (the client still splits under its own --osrm-max-table-size).
    "$BIN/osrm-routed" -i 127.0.0.1 -p "$port" -t 1 -a MLD --max-table-size 1000 \
        "$GRID/grid.osrm" >"$RUN/routed.log" 2>&1 &
    pid=$!
    echo "$pid" >"$RUN/pid"
    local i
    for i in $(seq 100); do
        if curl -fsS "http://127.0.0.1:$port/nearest/v1/driving/-118.25,34.05" >/dev/null 2>&1; then
            echo "http://127.0.0.1:$port" | tee "$RUN/url"
            return 0
        fi
        kill -0 "$pid" 2>/dev/null || { cat "$RUN/routed.log" >&2; return 1; }
        sleep 0.1
    done
    echo "osrm-routed did not answer within 10 s" >&2
    kill "$pid"
    return 1
}

stop() {
    [[ -f $RUN/pid ]] || return 0
    kill "$(cat "$RUN/pid")" 2>/dev/null || true
    rm -f "$RUN/pid" "$RUN/url"
}

case ${1:-} in
    prepare) install && build_grid ;;
    start) install && build_grid && start ;;
    stop) stop ;;
    graph) echo "$GRID/grid.osrm" ;;
    bin) echo "$BIN" ;;
    *) sed -n '2,13p' "$0" >&2; exit 2 ;;
esac
