#!/usr/bin/env bash
# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
#
# Create or update .venv (Python 3.11) with everything needed to run and test
# rotor_crack_monitor from this source tree. Idempotent: when the stamp file is newer than
# every requirement/packaging file, pip is not run at all.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
STAMP="$VENV/.setup-stamp"
PYTHON="${RCM_PYTHON:-python3.11}"
INPUTS=(requirements.txt requirements-dev.txt setup.py setup.cfg package.xml)

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating $VENV with $PYTHON"
    "$PYTHON" -m venv "$VENV"
    rm -f "$STAMP"
fi

# Headless Chromium renders the HTML report in test/test_report.py; a Debian package, not a
# pip one. Installed only when missing and we are root; otherwise say what to do.
if [ ! -x /usr/bin/chromium ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get > /dev/null; then
        echo "setup: apt-get install chromium (for test/test_report.py)"
        apt-get update && apt-get install -y --no-install-recommends chromium
    else
        echo "setup: /usr/bin/chromium is missing; test/test_report.py needs it: run" \
             "'sudo apt-get install -y --no-install-recommends chromium'" >&2
    fi
fi

# test/foxglove: Foxglove's own TypeScript libraries (test/test_foxglove_js.py), pinned by
# package-lock.json. `npm ci` only when node_modules is missing or older than the lock file
# (npm writes node_modules/.package-lock.json on every install), so a rerun costs nothing.
FOXGLOVE_JS="$ROOT/test/foxglove"
if [ -f "$FOXGLOVE_JS/package-lock.json" ]; then
    if ! command -v npm > /dev/null; then
        echo "setup: npm is missing; test/test_foxglove_js.py needs Node.js and npm" >&2
    elif [ ! -f "$FOXGLOVE_JS/node_modules/.package-lock.json" ] \
            || [ "$FOXGLOVE_JS/package-lock.json" -nt "$FOXGLOVE_JS/node_modules/.package-lock.json" ]; then
        echo "setup: npm ci in test/foxglove"
        (cd "$FOXGLOVE_JS" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
    fi
fi

up_to_date=1
if [ ! -f "$STAMP" ]; then
    up_to_date=0
else
    for f in "${INPUTS[@]}"; do
        if [ "$f" -nt "$STAMP" ]; then
            echo "setup: $f changed since last setup"
            up_to_date=0
        fi
    done
fi

if [ "$up_to_date" = 1 ]; then
    echo "setup: $VENV is up to date (delete $STAMP to force a reinstall)"
    exit 0
fi

PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)
echo "setup: pip install -r requirements-dev.txt"
"${PIP[@]}" install -q -r requirements-dev.txt
echo "setup: pip install -e . --no-deps"
"${PIP[@]}" install -q -e . --no-deps
touch "$STAMP"
echo "setup: done ($VENV)"
