#!/usr/bin/env bash
# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
#
# Set up the venv (fast when nothing changed), then run the test suite.
# Arguments are passed to pytest, e.g.  bash scripts/test.sh -m 'not slow' -x; without
# arguments the whole suite runs in two phases (below).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck source=scripts/env.sh
source scripts/env.sh
echo "test: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"

run_pytest() {
    set +e
    .venv/bin/python -m pytest "$@"
    local rc=$?
    set -e
    if [ "$rc" -eq 5 ]; then
        echo "test: pytest collected no tests; treating that as a failure" >&2
        return 1
    fi
    return "$rc"
}

if [ "$#" -gt 0 ]; then
    run_pytest "$@"
    exit $?
fi
# The whole suite in two phases: the tests without a ROS graph on both cores (pytest-xdist,
# numerical and CPU bound), then the ROS graph tests one at a time, because their nodes run
# at real time and miss deadlines when another test takes a core.
rc=0
run_pytest -m 'not ros' -n 2 --junitxml=.pytest-not-ros.xml || rc=$?
run_pytest -m ros --junitxml=.pytest-ros.xml || rc=$?
exit "$rc"
