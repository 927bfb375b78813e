# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The rig with a speed profile (core/rig/speed_profile.py): each against independent numbers."""

import dataclasses

import numpy as np
import pytest

from rotor_crack_monitor.core.model import analysis
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import Damping
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import integrate
from rotor_crack_monitor.core.rig import nuisances as nz
from rotor_crack_monitor.core.rig import simulator as rig
from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile

TWO_PI = 2.0 * np.pi
FIELDS = ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s')


@pytest.fixture(scope='module')
def rig_cfg():
    return load_rig()


def _ramp_angle(t, f0, f1, duration):
    """Closed-form integral of the ramp f0 -> f1 over `duration`, f1 after [rad]."""
    t = np.asarray(t, dtype=float)
    up = TWO_PI * (f0 * t + 0.5 * (f1 - f0) / duration * t**2)
    end = TWO_PI * 0.5 * (f0 + f1) * duration
    return np.where(t <= duration, up, end + TWO_PI * f1 * (t - duration))


def _harmonic(rec, k, window):
    """Local kX amplitudes (n_windows, 6) [m]: LS fit of 1, t, cos k phi, sin k phi."""
    amps, speeds = [], []
    for s in range(0, len(rec) - window + 1, window):
        sl = slice(s, s + window)
        t, ph = rec.t_s[sl], rec.shaft_angle_rad[sl]
        basis = np.column_stack([np.ones(window), t - t.mean(), np.cos(k * ph),
                                 np.sin(k * ph)])
        c = np.linalg.lstsq(basis, rec.probes_m[sl], rcond=None)[0]
        amps.append(np.hypot(c[2], c[3]))
        speeds.append(np.interp(t.mean(), rec.t_s, rec.shaft_speed_rad_s))
    return np.array(amps), np.array(speeds)


def test_specs_parse_to_si(tmp_path):
    const = SpeedProfile.parse('27')
    assert const.is_constant and const.initial_speed_hz == 27.0
    np.testing.assert_allclose(const.speed([0.0, 5.0]), TWO_PI * 27.0)
    ramp = SpeedProfile.parse('ramp:20:50:30')
    assert not ramp.is_constant
    np.testing.assert_allclose(ramp.speed([0.0, 15.0, 30.0, 99.0]) / TWO_PI, [20, 35, 50, 50])
    np.testing.assert_allclose(ramp.acceleration([1.0, 31.0]), [TWO_PI, 0.0])
    csv = tmp_path / 'run_up.csv'
    csv.write_text('# a run-up\nt_s,speed_hz\n0.5, 10\n1.5,30  # up\n\n2.5,30\n')
    prof = SpeedProfile.parse('run_up.csv', base_dir=tmp_path)
    np.testing.assert_array_equal(prof.times_s, [0.5, 1.5, 2.5])
    np.testing.assert_array_equal(prof.speeds_rad_s, TWO_PI * np.array([10.0, 30.0, 30.0]))
    # held at the first speed before the first row: angle 10 Hz * t there
    np.testing.assert_allclose(prof.angle([0.25, 0.5, 1.5, 3.0]),
                               TWO_PI * np.array([2.5, 5.0, 5.0 + 20.0, 25.0 + 45.0]))
    assert SpeedProfile.parse(str(csv)).describe()['speeds_hz'] == [10.0, 30.0, 30.0]


@pytest.mark.parametrize('spec, message', [
    ('-3', 'negative speed'),
    ('ramp:20:-5:10', 'negative speed'),
    ('ramp:20:50', 'three numbers'),
    ('ramp:20:fifty:10', 'must be numbers'),
    ('ramp:20:50:0', 'must be > 0'),
    ('ramp:20:900:10', 'above 500 Hz'),
    ('', 'empty'),
    ('no_such_profile.csv', 'not a readable CSV'),
])
def test_bad_specs_say_why(spec, message):
    with pytest.raises(ConfigError, match=message):
        SpeedProfile.parse(spec)


@pytest.mark.parametrize('text, message', [
    ('t_s,speed_hz\n0,20\n', 'at least two rows'),
    ('0,20\n2,30\n1,40\n', 'strictly increasing'),
    ('0,20\n1,30\n1,40\n', 'short ramp'),
    ('0,20\n1,30,5\n', 'line 2'),
    ('0,20\n1,-30\n', 'negative speed'),
    ('-1,20\n1,30\n', 'first time'),
])
def test_bad_csv_profiles_say_why(tmp_path, text, message):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        SpeedProfile.parse(str(path))


def test_constant_profile_is_todays_rig_bit_for_bit(rig_cfg, tmp_path):
    cfg = rig.load_simulation()
    settings = dataclasses.replace(cfg.settings, noise_std_m=1e-7, seed=2)
    flat = tmp_path / 'flat.csv'
    flat.write_text('0,27\n10,27\n')
    for nuisances in (None, dataclasses.replace(nz.preset('typical'), seed=5)):
        runs = [rig.RigSimulator(rig_cfg, cfg.crack, cfg.amb, settings, None, nuisances,
                                 speed_profile=spec).advance(400)
                for spec in (None, '27', SpeedProfile.constant(27.0), str(flat))]
        for other in runs[1:]:
            for name in FIELDS:
                np.testing.assert_array_equal(getattr(other, name), getattr(runs[0], name))
    with pytest.raises(ConfigError, match='give one of them'):
        rig.RigSimulator(rig_cfg, speed_hz=27.0, speed_profile='27')


def test_angle_is_the_integral_of_the_ramp_speed(rig_cfg):
    # ramp 20 -> 50 Hz over 1.5 s, run 2 s: the published angle and speed are the closed form
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.4), speed_profile='ramp:20:50:1.5')
    rec = sim.advance(2000)
    np.testing.assert_allclose(rec.shaft_angle_rad, _ramp_angle(rec.t_s, 20.0, 50.0, 1.5),
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(rec.shaft_speed_rad_s,
                               TWO_PI * np.minimum(20.0 + 20.0 * rec.t_s, 50.0), rtol=1e-13)
    np.testing.assert_allclose(sim.shaft_angle(rec.t_s), rec.shaft_angle_rad, atol=1e-9)
    assert sim.refactorisations == 5  # at 25, 30, .., 45 Hz: every SPEED_TOLERANCE_HZ = 5 Hz
    assert rig.run_info(sim)['speed_profile']['spec'] == 'ramp:20:50:1.5'


def test_run_up_streaming_equals_one_shot(rig_cfg):
    kw = {'speed_profile': 'ramp:25:45:0.5',
          'nuisances': dataclasses.replace(nz.preset('typical'), seed=1)}
    one = rig.RigSimulator(rig_cfg, **kw).advance(700)
    sim = rig.RigSimulator(rig_cfg, **kw)
    parts = [sim.advance(n) for n in (1, 37, 200, 62, 400)]
    for name in FIELDS:
        np.testing.assert_array_equal(np.concatenate([getattr(p, name) for p in parts]),
                                      getattr(one, name))


def test_varying_speed_integrator_is_the_implicit_trapezoid(rig_cfg):
    # the fast integrator, factorised once at 20 Hz with the speed going to 50 Hz in 50 ms
    # (no refactorisation: the whole change is the predictor-corrector remainder), against the
    # textbook Newmark with D(t_{n+1}) = Dd + Omega(t_{n+1}) G fully implicit (dense solves)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.4), speed_profile='ramp:20:50:0.05')
    lat = sim.model.lateral_dofs
    ix = np.ix_(lat, lat)
    steps = 600
    dt = sim.step_s
    t = np.arange(steps + 1) * dt
    omega = sim.profile.speed(t)
    phi = sim.profile.angle(t)
    unb = sim.model.unbalance_force(phi, omega, sim.profile.acceleration(t))
    fast = integrate.NewmarkIntegrator(sim._mass, sim._damping, sim._stiffness, dt,
                                       sim.crack_stiffness,
                                       gyroscopic=sim.model.gyroscopic[ix])
    q, v = sim.q.copy(), sim.v.copy()
    idx = np.arange(lat.size)
    out = fast.run(q, v, phi, sim._point_index[:2], unb, sim._gravity, 1, idx,
                   speed_offsets=omega - omega[0])
    dense = integrate.DenseNewmark(sim._mass, sim._damping, sim._stiffness, dt,
                                   fast.stiffness_at)
    sel = np.zeros((lat.size, 2))
    sel[sim._point_index[:2], [0, 1]] = 1.0
    qd, vd = sim.q.copy(), sim.v.copy()
    ad = integrate.consistent_acceleration(sim._mass, sim._damping, fast.stiffness_at(0.0),
                                           qd, vd, sim._gravity + sel @ unb[0])
    ref = np.zeros_like(out)
    for n in range(steps):
        ref[n] = qd
        qd, vd, ad = dense.step(qd, vd, ad, phi[n + 1], sim._gravity + sel @ unb[n + 1],
                                sim.model.damping_at(omega[n + 1])[ix])
    span = np.ptp(ref, axis=0).max()
    diff = np.abs(out - ref).max() / span
    # the constant-speed fast integrator misses the change of G: a much larger error
    frozen = integrate.NewmarkIntegrator(sim._mass, sim._damping, sim._stiffness, dt,
                                         sim.crack_stiffness)
    qf, vf = sim.q.copy(), sim.v.copy()
    off = np.abs(frozen.run(qf, vf, phi, sim._point_index[:2], unb, sim._gravity, 1, idx)
                 - ref).max() / span
    # measured: diff 2.7e-8 (predictor and one corrector; the extrapolated v_{n+1} alone gave
    # 2.2e-6), off 4.8e-4
    assert diff < 1e-2 * off and diff < 3e-7, (diff, off)


def _step_map(integ, n, offset_rad_s, angle_rad):
    """(3n, 3n) map of one kernel step on (q_n, v_n, v_{n-1}), unforced, at a fixed angle."""
    gyro = integ.gyroscopic
    cols = []
    for j in range(3 * n):
        e = np.zeros(3 * n)
        e[j] = 1.0
        q, v = e[:n].copy(), e[n:2 * n].copy()
        integ._gv_prev = gyro @ e[2 * n:]
        integ._has_history = True
        v_old = v.copy()
        integ.run(q, v, np.full(2, angle_rad), np.zeros(0, dtype=np.int64), np.zeros((2, 0)),
                  np.zeros(n), 1, np.arange(1), speed_offsets=np.full(2, offset_rad_s))
        cols.append(np.concatenate([q, v, v_old]))
    return np.column_stack(cols)


def _implicit_map(mass, damping, stiffness, dt):
    """(2n, 2n) textbook trapezoid (Newmark 1/4, 1/2) with every matrix implicit."""
    n = mass.shape[0]
    a0, a1, a2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
    solve = np.linalg.inv(stiffness + a0 * mass + a1 * damping)
    dq = solve @ np.hstack([-2.0 * stiffness, a2 * mass])
    eye, zero = np.eye(n), np.zeros((n, n))
    return np.vstack([np.hstack([eye, zero]) + dq, a1 * dq - np.hstack([zero, eye])])


@pytest.mark.parametrize('asymmetry', [False, True], ids=['crack kernel', 'blocks kernel'])
def test_a_speed_held_off_the_reference_decays_as_the_implicit_trapezoid(rig_cfg, asymmetry):
    # The speed 0.5 Hz and 5 Hz (the refactorisation tolerance) from the factorised reference
    # for good: the growth rate ln|z|/dt of the fast step's largest eigenvalue z against the
    # fully implicit trapezoid's at the true speed (which, A-stable, decays as the model's
    # least damped mode; -2.2e-3 1/s on the paper rig). The extrapolated correction alone
    # grew the 4.93 kHz mode at 0.25 1/s per Hz of offset (blown up after minutes of a
    # `plant` load cycle); a fixed angle and a crack (+ an asymmetric element) keep the step
    # time-invariant.
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(element=16, depth=0.4))
    blocks = [nz.AsymmetryStiffness(sim.model, 20, nz.TYPICAL_ASYMMETRY, 0.7)] if asymmetry else []
    lat = sim.model.lateral_dofs
    ix = np.ix_(lat, lat)
    gyro = sim.model.gyroscopic[ix]
    fast = integrate.NewmarkIntegrator(sim._mass, sim._damping, sim._stiffness, sim.step_s,
                                       sim.crack_stiffness, blocks=blocks, gyroscopic=gyro)
    angle = 0.3
    for offset_hz in (0.5, 5.0):
        offset = TWO_PI * offset_hz
        z_fast = np.abs(np.linalg.eigvals(_step_map(fast, lat.size, offset, angle))).max()
        damping = sim.model.damping_at(sim.speed_rad_s + offset)[ix]
        implicit = _implicit_map(sim._mass, damping, fast.stiffness_at(angle), sim.step_s)
        z_implicit = np.abs(np.linalg.eigvals(implicit)).max()
        rate_fast = np.log(z_fast) / sim.step_s
        rate_implicit = np.log(z_implicit) / sim.step_s
        assert rate_implicit < 0.0
        assert rate_fast < 0.0 and abs(rate_fast - rate_implicit) < 1e-4, (
            offset_hz, rate_fast, rate_implicit)


def _run_up(rig_cfg, dt, tol_hz=None, fs=1250.0, seconds=0.8):
    settings = rig.SimulationSettings(integration_step_s=dt, sample_rate_hz=fs)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.4), settings=settings,
                           speed_profile='ramp:20:50:2')
    if tol_hz is not None:
        sim.speed_tolerance_rad_s = TWO_PI * tol_hz
    return sim.advance(int(round(seconds * fs)))


def test_run_up_1x_and_2x_converge_second_order_and_the_tolerance_is_negligible(rig_cfg):
    # 15 Hz/s run-up with a 40 % crack; step halving dt, dt/2, dt/4 (Richardson: no reference)
    recs = [_run_up(rig_cfg, dt) for dt in (4e-4, 2e-4, 1e-4)]
    for k in (1, 2):
        amps = [_harmonic(r, k, 125)[0][2:] for r in recs]  # from 0.2 s: past the start
        e1 = np.abs(amps[0] - amps[1]).max() / amps[2].max()
        e2 = np.abs(amps[1] - amps[2]).max() / amps[2].max()
        assert abs(np.log2(e1 / e2) - 2.0) < 0.35, (k, e1, e2)
    # refactorising every sample (tolerance 0) changes the samples by < 1e-3 of dt's error
    exact = _run_up(rig_cfg, 1e-4, tol_hz=0.0)
    span = np.ptp(exact.probes_m, axis=0).max()
    dt_error = np.abs(recs[1].probes_m - recs[2].probes_m).max() / span
    tol_error = np.abs(recs[2].probes_m - exact.probes_m).max() / span
    assert tol_error < 1e-3 * dt_error, (tol_error, dt_error)


def test_unbalance_run_up_through_the_critical_is_the_frequency_response(rig_cfg):
    # healthy rotor with shaft damping D = a M (zeta ~ 6 % at the 37.1 Hz critical) run up
    # 25 -> 45 Hz in 20 s (1 Hz/s): the 1X amplitude is the steady |H(Omega)| m e Omega^2
    # of the model's own frequency response (G Omega, damping at that speed) at each speed
    damped = dataclasses.replace(rig_cfg, damping=Damping(rayleigh_mass_per_s=30.0))
    settings = rig.SimulationSettings(integration_step_s=2e-4, sample_rate_hz=1000.0)
    sim = rig.RigSimulator(damped, rig.CrackSpec(depth=0.0), settings=settings,
                           speed_profile='ramp:25:45:20')
    rec = sim.advance(20000)
    amp, speed = _harmonic(rec, 1, 100)
    f_hz = speed / TWO_PI
    frf = np.abs(analysis.unbalance_response(sim.model, sim.model, f_hz,
                                             sim.model.probe_selection))
    rel = np.abs(amp / frf - 1.0).max(axis=1)
    far = (f_hz < 32.0) | (f_hz > 42.0)
    assert rel.max() < 0.03, rel.max()   # the sweep's lag, largest on the flanks of the peak
    assert rel[far].max() < 0.005, rel[far].max()
    peak, peak_frf = amp[:, 0].max(), frf[:, 0].max()
    assert abs(peak / peak_frf - 1.0) < 0.01
    assert abs(f_hz[np.argmax(amp[:, 0])] - f_hz[np.argmax(frf[:, 0])]) < 0.5


def test_speed_step_and_speeds_far_off_run_without_trouble(rig_cfg, tmp_path):
    # a 27 -> 40 Hz step in 5 ms, a run far past the critical, and a start from rest
    step = tmp_path / 'step.csv'
    step.write_text('t_s,speed_hz\n0,27\n0.2,27\n0.205,40\n')
    for spec in (str(step), 'ramp:27:120:0.3', 'ramp:0:30:0.5'):
        sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.4), speed_profile=spec)
        rec = sim.advance(600)
        assert np.all(np.isfinite(rec.probes_m)) and np.abs(rec.probes_m).max() < 0.05
        np.testing.assert_allclose(rec.shaft_speed_rad_s, sim.profile.speed(rec.t_s),
                                   rtol=1e-12, atol=1e-9)


def test_simulate_cli_speed_profile_reaches_the_bag(tmp_path, capsys):
    from rotor_crack_monitor import cli
    from rotor_crack_monitor.io import bag

    out = tmp_path / 'run_up'
    assert cli.main(['simulate', '--duration', '0.4', '--speed-profile', 'ramp:20:30:0.2',
                     '--out', str(out)]) == 0
    assert 'speed profile ramp:20:30:0.2' in capsys.readouterr().out
    rec = bag.read_rig_record(out)
    expected = rig.simulate(load_rig(), rig.load_simulation().crack, 0.4,
                            rig.load_simulation().amb, speed_profile='ramp:20:30:0.2')
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(rec, name), getattr(expected, name))
    np.testing.assert_allclose(rec.shaft_speed_rad_s[[0, 100, 399]] / TWO_PI, [20, 25, 30])
    info = bag.read_rig_info(out)
    assert info['speed_profile']['spec'] == 'ramp:20:30:0.2' and info['speed_hz'] == 20.0
    for argv, message in ((['--speed-profile', 'ramp:1:2'], 'three numbers'),
                          (['--speed-profile', '30', '--speed', '30'], 'give one of them')):
        bad = tmp_path / 'bad'
        assert cli.main(['simulate', '--duration', '0.1', '--out', str(bad)] + argv) == 2
        assert message in capsys.readouterr().err
        assert not bad.exists()


def test_rig_node_parameter_speed_profile(tmp_path):
    from rotor_crack_monitor.nodes import rig as rig_node

    p = {param.name: param.default for param in rig_node.PARAMS}
    assert rig_node.validate_parameters(p) is None
    assert rig_node.simulator_from_parameters(p).profile.is_constant
    ramp = rig_node.simulator_from_parameters({**p, 'speed_profile': 'ramp:20:50:30'})
    assert ramp.profile.spec == 'ramp:20:50:30' and ramp.rig.speed_hz == 20.0
    csv = tmp_path / 'p.csv'
    csv.write_text('0,27\n1,27\n')
    const = rig_node.simulator_from_parameters({**p, 'speed_profile': str(csv),
                                                'speed_hz': 99.0})  # the profile wins
    assert const.rig.speed_hz == 27.0 and const.profile.is_constant
    reason = rig_node.validate_parameters({**p, 'speed_profile': 'ramp:20:-1:5'})
    assert reason.startswith('speed_profile:') and 'negative speed' in reason
    with pytest.raises(ConfigError, match='speed_profile: .*strictly increasing'):
        csv.write_text('0,27\n1,28\n0.5,29\n')
        rig_node.simulator_from_parameters({**p, 'speed_profile': str(csv)})
