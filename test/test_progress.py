# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The progress bar: drawn on a terminal (a real pseudo-terminal), silent on pipes and files."""

import io
import os
import pty
import subprocess
import sys

from rotor_crack_monitor.progress import Progress
from rotor_crack_monitor.progress import progress


class _Tty(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self):
        return True


def test_silent_when_not_a_terminal():
    stream = io.StringIO()
    with Progress('work', 10, 's', stream=stream) as bar:
        for i in range(10):
            bar.update(i + 1)
    assert list(progress(range(5), 'loop', stream=stream)) == list(range(5))
    assert stream.getvalue() == ''


def test_bar_on_a_terminal_ends_at_100_percent_with_a_newline():
    stream = _Tty()
    with Progress('simulate', 6.0, 's', stream=stream, min_interval_s=0.0) as bar:
        for i in range(6):
            bar.update(i + 1.0)
    text = stream.getvalue()
    assert text.count('\r') == 6 and text.endswith('\n')
    last = text.rstrip('\n').split('\r')[-1]
    assert last.startswith('simulate [' + '#' * 24 + ']') and '100%' in last and '6/6 s' in last


def test_redraws_are_throttled_but_the_end_is_always_drawn():
    stream = _Tty()
    with Progress('x', 1000, stream=stream, min_interval_s=3600.0) as bar:
        for i in range(1000):
            bar.update(i + 1)
    assert stream.getvalue().count('\r') == 2          # the first draw and the final one
    assert '1000/1000' in stream.getvalue()


def test_line_fraction_and_eta():
    bar = Progress('a', 8.0, 'cracks', enabled=False)
    bar.update(2.0)
    line = bar.line(elapsed_s=10.0)
    assert '25%' in line and '2/8 cracks' in line and 'eta 30 s' in line
    assert line.count('#') == 6                        # 24 * 0.25


def test_simulate_draws_on_a_pty_and_not_on_a_pipe(tmp_path):
    # a pipe: nothing but the command's own messages, no carriage return
    proc = subprocess.run(
        [sys.executable, '-m', 'rotor_crack_monitor.cli', 'simulate', '--duration', '0.3',
         '--out', str(tmp_path / 'piped')], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert '\r' not in proc.stderr and 'simulate [' not in proc.stderr
    # a real pseudo-terminal on stderr: the bar is drawn and completed
    leader, follower = pty.openpty()
    try:
        proc = subprocess.run(
            [sys.executable, '-m', 'rotor_crack_monitor.cli', 'simulate', '--duration', '0.3',
             '--out', str(tmp_path / 'tty')], stdout=subprocess.PIPE, stderr=follower,
            timeout=300)
        os.close(follower)
        follower = None
        chunks = []
        while True:
            try:
                data = os.read(leader, 4096)
            except OSError:                 # EIO: the child side is closed
                break
            if not data:
                break
            chunks.append(data)
    finally:
        if follower is not None:
            os.close(follower)
        os.close(leader)
    assert proc.returncode == 0
    text = b''.join(chunks).decode()
    assert '\r' in text and 'simulate [' in text and '100%' in text
