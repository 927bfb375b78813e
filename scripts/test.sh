#!/usr/bin/env bash
# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
#
# Set up the venv (fast when nothing changed), then run the test suite.
# Arguments are passed to pytest, e.g.  bash scripts/test.sh -m 'not slow' -x
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck source=scripts/env.sh
source scripts/env.sh
echo "test: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"

set +e
.venv/bin/python -m pytest "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
    echo "test: pytest collected no tests; treating that as a failure" >&2
    exit 1
fi
exit "$rc"
