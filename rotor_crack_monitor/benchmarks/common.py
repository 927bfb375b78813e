# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Timing helpers shared by the benchmarks.

Times are wall-clock seconds (`time.perf_counter`). A benchmark reports the best of a few
repeats (the least disturbed by other load) of both the candidate and a baseline measured in
the same run, and their ratio, which is what stays comparable between noisy machines.
"""

from dataclasses import dataclass
import os
import statistics
import time

from rotor_crack_monitor.progress import progress


@dataclass(frozen=True)
class Timing:
    """
    Repeated wall-clock timings of one callable.

    Attributes
    ----------
    label : what was timed
    times_s : (n_repeat,) seconds per repeat
    result : the return value of the last call

    """

    label: str
    times_s: tuple
    result: object = None

    @property
    def best_s(self) -> float:
        """Fastest repeat [s]."""
        return min(self.times_s)

    @property
    def median_s(self) -> float:
        """Median repeat [s]."""
        return statistics.median(self.times_s)


def measure(label: str, func, repeat: int = 3, warmup: bool = True) -> Timing:
    """Call `func()` `repeat` times (after one untimed warm-up call if `warmup`)."""
    if repeat < 1:
        raise ValueError(f'repeat must be >= 1, got {repeat}')
    if warmup:
        func()
    times = []
    result = None
    for _ in progress(range(repeat), f'bench: {label}', unit='runs'):  # terminal only
        start = time.perf_counter()
        result = func()
        times.append(time.perf_counter() - start)
    return Timing(label=label, times_s=tuple(times), result=result)


def blas_threads() -> str:
    """Return the BLAS thread settings from the environment, for the report header."""
    names = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')
    return ', '.join(f'{n}={os.environ.get(n, "unset")}' for n in names)


def print_header(name: str, description: str) -> None:
    """Print the benchmark's name, description and the thread settings."""
    print(f'benchmark {name}: {description}')
    print(f'  {blas_threads()} (set OPENBLAS_NUM_THREADS=1 for one core)')


def print_timing(t: Timing, note: str = '') -> None:
    """Print one timing line: best and median of the repeats."""
    extra = f'  {note}' if note else ''
    print(f'  {t.label:<40s} best {t.best_s:8.3f} s   median {t.median_s:8.3f} s'
          f'   ({len(t.times_s)} runs){extra}')


def print_ratio(candidate: Timing, baseline: Timing, target_s: float | None = None) -> float:
    """Print and return the speed-up baseline / candidate (best times) and the target check."""
    ratio = baseline.best_s / candidate.best_s
    print(f'  speed-up vs baseline: {ratio:.1f}x ({baseline.label} / {candidate.label})')
    if target_s is not None:
        verdict = 'meets' if candidate.best_s <= target_s else 'MISSES'
        print(f'  target {target_s:g} s: {verdict} ({candidate.best_s:.3f} s)')
    return ratio
