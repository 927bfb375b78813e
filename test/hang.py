# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The tests' guard against a hang: a body that runs too long fails instead of waiting."""

import contextlib
import signal


@contextlib.contextmanager
def no_hang(seconds: int):
    """Fail (instead of waiting forever) if the body runs longer than `seconds` [s]."""
    def on_alarm(*_):
        raise AssertionError(f'no result after {seconds} s: hang')
    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
