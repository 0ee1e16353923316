#!/usr/bin/env bash
# Installs what the browser test needs, idempotently: Debian's Chromium (/usr/bin/chromium)
# and Playwright for Python, which drives that binary (no `playwright install`: the machine
# reaches package registries only, not browser downloads).
set -euo pipefail
if ! command -v chromium >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
fi
if ! python3 -c "import playwright" 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check "playwright==1.65.*"
fi
chromium --version
python3 -c "import importlib.metadata as m; print('playwright', m.version('playwright'))"
