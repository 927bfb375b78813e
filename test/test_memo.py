# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The on-disk memo of library calls (`core.memo`) and the pole placement that uses it.

A hit returns what the call returns (compared with scipy.signal.place_poles called directly);
any change of the inputs is another key; a corrupt, truncated or foreign entry and a cache
that is turned off or cannot be written are misses, never errors.
"""

import numpy as np
import pytest
import scipy.signal

from rotor_crack_monitor.core import memo
from rotor_crack_monitor.core.monitor.observer import placed_gain


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(memo.ENV_DIR, str(tmp_path / 'cache'))
    return tmp_path / 'cache'


def _system(seed=3, n=6, p=3):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    c = rng.normal(size=(p, n))
    wanted = -np.arange(1.0, n + 1.0) * 2.0
    return a, c, wanted


@pytest.mark.filterwarnings('ignore:Convergence was not reached')
def test_hit_equals_the_library_call_and_skips_it(cache, monkeypatch):
    a, c, wanted = _system()
    direct = scipy.signal.place_poles(a.T, c.T, wanted, method='YT', maxiter=2)
    gain, err = placed_gain(a, c, wanted)
    np.testing.assert_array_equal(gain, direct.gain_matrix.T)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a - gain @ c).real), np.sort(wanted),
                               rtol=1e-8)
    assert err < 1e-8
    assert len(list((cache / 'place_poles').glob('*.npz'))) == 1

    def refuse(*_args, **_kwargs):
        raise AssertionError('a hit must not place the poles again')

    monkeypatch.setattr(scipy.signal, 'place_poles', refuse)
    gain2, err2 = placed_gain(a, c, wanted)
    np.testing.assert_array_equal(gain2, gain)
    assert err2 == err


def test_any_change_of_the_inputs_is_another_key():
    a, c, wanted = _system()
    base = memo.key('k', (a, c, wanted), ('YT', 2))
    a2 = a.copy()
    a2[0, 0] = np.nextafter(a2[0, 0], np.inf)
    assert memo.key('k', (a2, c, wanted), ('YT', 2)) != base
    assert memo.key('k', (a, c, wanted), ('YT', 3)) != base
    assert memo.key('k', (a.reshape(3, 12), c, wanted), ('YT', 2)) != base    # shape
    assert memo.key('k', (a.astype(np.float32), c, wanted), ('YT', 2)) != base
    assert memo.key('other', (a, c, wanted), ('YT', 2)) != base
    assert memo.key('k', (a, c, wanted), ('YT', 2)) == base


def test_corrupt_truncated_or_foreign_entries_are_misses(cache):
    digest = memo.key('t', (np.arange(3.0),), ())
    assert memo.store('t', digest, value=np.arange(3.0))
    path = cache / 't' / f'{digest}.npz'
    np.testing.assert_array_equal(memo.load('t', digest, ('value',))['value'], np.arange(3.0))
    path.write_bytes(path.read_bytes()[:40])                       # truncated
    assert memo.load('t', digest, ('value',)) is None
    path.write_text('not a zip file')                              # corrupt
    assert memo.load('t', digest, ('value',)) is None
    other = memo.key('t', (np.arange(4.0),), ())
    assert memo.store('t', other, value=np.arange(4.0))
    (cache / 't' / f'{other}.npz').replace(path)                   # another key's file
    assert memo.load('t', digest, ('value',)) is None
    assert memo.store('t', digest, value=np.arange(3.0))           # rewritten whole
    assert memo.load('t', digest, ('missing',)) is None
    assert not list((cache / 't').glob('.tmp_*'))


def test_cache_off_or_unwritable_is_a_miss_not_an_error(tmp_path, monkeypatch):
    a, c, wanted = _system(seed=5)
    monkeypatch.setenv(memo.ENV_DIR, '')
    assert memo.cache_dir() is None
    assert not memo.store('t', 'x', value=np.zeros(1))
    assert memo.load('t', 'x', ('value',)) is None
    gain_off, _ = placed_gain(a, c, wanted)
    blocker = tmp_path / 'file'
    blocker.write_text('a file where the cache directory should be')
    monkeypatch.setenv(memo.ENV_DIR, str(blocker))
    gain_blocked, _ = placed_gain(a, c, wanted)
    np.testing.assert_array_equal(gain_blocked, gain_off)


def test_default_location_follows_xdg_cache_home(tmp_path, monkeypatch):
    monkeypatch.delenv(memo.ENV_DIR, raising=False)
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'xdg'))
    assert memo.cache_dir() == tmp_path / 'xdg' / 'rotor_crack_monitor'
    monkeypatch.delenv('XDG_CACHE_HOME')
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))
    assert memo.cache_dir() == tmp_path / 'home' / '.cache' / 'rotor_crack_monitor'
