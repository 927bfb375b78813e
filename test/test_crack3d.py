# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Our crack element against the stored 3D elasticity reference (issue 24).

The 3D numbers come from scripts/crack3d/crack3d_reference.py (gmsh + scikit-fem, not a test
dependency) and ROSS's from scripts/crack3d/ross_mayes_oracle.py; both are stored in
test/data/crack3d/. Compliances are per 1 / (E R^3). The reference for an element of any
length is the 3D far-field added compliance (the longest stored segment, L/D = 3): a beam
element that holds the crack must carry the crack's whole extra rotation, whatever its length.
"""

import json
import math
import pathlib

import numpy as np
import pytest

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import crack
from rotor_crack_monitor.core.rig import crack_compliance as cc

DATA = pathlib.Path(__file__).resolve().parent / 'data' / 'crack3d'
REF = json.loads((DATA / 'crack3d_reference.json').read_text())
ROSS = json.loads((DATA / 'ross_mayes_oracle.json').read_text())
NU = REF['poisson_ratio']
RADIUS_M = 0.5 * 0.015875
YOUNG_PA = 201.1e9
SCALE = YOUNG_PA * RADIUS_M**3          # compliance [rad/(N m)] -> x E R^3
LONGEST = max(c['l_over_d'] for c in REF['cases'])
FAR = {c['a_over_d']: (c['added_x_e_r3'], c['added_y_e_r3'])
       for c in REF['cases'] if c['l_over_d'] == LONGEST}
DEPTHS = sorted(FAR)                    # a/D 0.1 .. 0.5
LENGTHS = [0.3, 0.5, 1.0, 2.0, 3.0]     # element l/D
TOLERANCE = 0.10                        # the issue's 10 %


def _ours(a_d, l_d, route=crack.DEFAULT_ROUTE):
    par, perp = cc.element_added_compliance(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                            YOUNG_PA, NU, route=route)
    return par * SCALE, perp * SCALE


def _worst(errors):
    key = max(errors, key=lambda k: abs(errors[k]))
    return key, errors[key]


# ------------------------------------------------------------------ the 3D reference itself

def test_closed_form_uncracked_cylinder():
    # L / (E I) of the uncracked cylinder on a crack-free mesh, both axes, to < 0.5 %
    assert len(REF['closed_form']) == 3
    for entry in REF['closed_form']:
        assert entry['exact_l_over_ei_e_r3'] == pytest.approx(
            2 * entry['l_over_d'] / (math.pi / 4))
        assert abs(entry['rel_error_x']) < 5e-3
        assert abs(entry['rel_error_y']) < 5e-3
    # and the tied (closed) crack on every cracked mesh is the uncracked cylinder
    for case in REF['cases']:
        for level in case['levels']:
            assert abs(level['tied_rel_error_x']) < 5e-3


def test_reference_covers_the_issue_grid():
    grid = {(c['a_over_d'], c['l_over_d']) for c in REF['cases']}
    assert grid == {(a, ld) for a in (0.1, 0.2, 0.3, 0.4, 0.5) for ld in (0.3, 1.0, 3.0)}
    assert all(len(c['levels']) >= 3 for c in REF['cases'])
    assert REF['versions']['gmsh'] and REF['versions']['scikit_fem']


def test_mesh_convergence_of_the_far_field():
    # added compliance grows monotonically with refinement (a stiff FE model) and the
    # Richardson error estimate of the far-field values is a few per cent at most
    for case in REF['cases']:
        if case['l_over_d'] != LONGEST:
            continue
        for ax in ('x', 'y'):
            values = [lv[f'added_{ax}_e_r3'] for lv in case['levels']]
            assert values == sorted(values)
            assert case[f'added_{ax}_error_estimate_e_r3'] < 0.04 * case[f'added_{ax}_e_r3']


@pytest.mark.skipif('full_model_check' not in REF, reason='run with --full-check')
def test_full_model_with_duplicated_nodes_agrees_with_the_half_model():
    check = REF['full_model_check']
    assert check['compliance_x_e_r3'] == pytest.approx(check['half_model_open_x_e_r3'],
                                                       rel=2e-3)
    assert check['compliance_y_e_r3'] == pytest.approx(check['half_model_open_y_e_r3'],
                                                       rel=2e-3)


# ------------------------------------------------------------------ the other sources

def test_strip_coefficients_reproduce_the_ross_papadopoulos_table():
    s = (1 - ROSS['poisson_ratio']**2) / (ROSS['youngs_modulus_pa']
                                          * (0.5 * ROSS['diameter_m'])**3)
    for case in ROSS['cases']:
        m = 2 * case['a_over_d']
        assert crack.papadopoulos_c55(m) * s == pytest.approx(case['c55_table_rad_per_n_m'],
                                                              rel=1e-4)
        assert cc.papadopoulos_c44(m) * s == pytest.approx(case['c44_table_rad_per_n_m'],
                                                           rel=1e-4)
        assert cc.papadopoulos_c45(m) * s == pytest.approx(case['c45_table_rad_per_n_m'],
                                                           rel=1e-4)


def test_ross_mayes_reconstruction_matches_ross():
    r = 0.5 * ROSS['diameter_m']
    for case in ROSS['cases']:
        par, perp = cc.ross_mayes_added_compliance(case['a_over_d'], r,
                                                   case['element_length_m'],
                                                   ROSS['youngs_modulus_pa'],
                                                   ROSS['poisson_ratio'])
        # tolerance: the table's 5 figures, against the intact l / (E I)
        tol = 1e-4 * case['l_over_ei']
        assert par == pytest.approx(case['added_alpha_rad_per_n_m'], abs=tol, rel=1e-3)
        assert perp == pytest.approx(case['added_beta_rad_per_n_m'], abs=tol, rel=1e-3)
        assert case['intact_rotation_alpha_per_n_m'] == pytest.approx(case['l_over_ei'],
                                                                      rel=1e-9)


def test_ross_mayes_open_element_is_not_positive_definite_for_long_elements():
    # ROSS reduces only the cantilever's tip translational stiffness (Kc[1, 1] / Ko[1, 1]);
    # for a long element and a deep crack the pure-moment flexibility turns negative
    case = next(c for c in ROSS['cases'] if c['l_over_d'] == 3.0 and c['a_over_d'] == 0.4)
    assert case['added_alpha_rad_per_n_m'] < 0.0


def test_pure_moment_rotation_does_not_depend_on_the_shear_parameter():
    for route in crack.ROUTES:
        for a_d in (0.1, 0.3, 0.5):
            for l_d in (0.3, 3.0):
                timo = cc.element_added_compliance(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                                   YOUNG_PA, NU, route=route)
                euler = cc.element_added_compliance(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                                    YOUNG_PA, NU, route=route,
                                                    shear_deformation=False)
                assert timo == pytest.approx(euler, rel=1e-9)
                losses = crack.second_moment_losses(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                                    YOUNG_PA, NU, route)
                j0 = math.pi * RADIUS_M**4 / 4
                closed = [cc.beam_added_compliance(dj, j0, l_d * 2 * RADIUS_M, YOUNG_PA)
                          for dj in losses]
                assert timo == pytest.approx(tuple(closed), rel=1e-8)


def test_element_par_is_the_strip_compliance_at_any_length():
    for a_d in DEPTHS:
        c55 = cc.strip_compliances(a_d, RADIUS_M, YOUNG_PA, NU)[0] * SCALE
        for l_d in LENGTHS:
            assert _ours(a_d, l_d)[0] == pytest.approx(c55, rel=1e-9)


# ------------------------------------------------------------------ our element against 3D

def _errors(index):
    out = {}
    for a_d in DEPTHS:
        for l_d in LENGTHS:
            p, q = _ours(a_d, l_d)
            p3, q3 = FAR[a_d]
            ours = (p, q, p - q)[index]
            ref = (p3, q3, p3 - q3)[index]
            out[(a_d, l_d)] = ours / ref - 1
    return out


def test_default_element_par_within_10_percent_of_3d():
    key, err = _worst(_errors(0))
    assert abs(err) <= TOLERANCE, f'a/D, l/D = {key}: {100 * err:+.1f} %'


def test_default_element_axis_difference_within_10_percent_of_3d():
    key, err = _worst(_errors(2))
    assert abs(err) <= TOLERANCE, f'a/D, l/D = {key}: {100 * err:+.1f} %'


def test_default_element_perp_within_10_percent_of_3d():
    key, err = _worst(_errors(1))
    assert abs(err) <= TOLERANCE, f'a/D, l/D = {key}: {100 * err:+.1f} %'


def test_default_element_added_compliance_does_not_depend_on_its_length():
    for index in (0, 1):
        for a_d in DEPTHS:
            values = [_ours(a_d, l_d)[index] for l_d in LENGTHS]
            spread = max(values) / min(values) - 1
            assert spread < 1e-9, f'axis {("par", "perp")[index]}, a/D {a_d}: {spread:.1%}'


def test_element_table_is_the_stored_3d_far_field():
    # crack.py's constants are the stored reference rounded to 5 significant figures
    assert crack.CRACK3D_A_OVER_D == tuple(DEPTHS)
    for a_d, par, perp in zip(DEPTHS, crack.CRACK3D_PAR_E_R3, crack.CRACK3D_PERP_E_R3):
        assert par == pytest.approx(FAR[a_d][0], rel=1e-4)
        assert perp == pytest.approx(FAR[a_d][1], rel=1e-4)


def test_perpendicular_ratio_interpolation_is_within_2_percent_of_a_cubic():
    # between the 3D points the ratio is linear; a cubic through the same six points (and the
    # shallow-crack limit r(0) = 0) bounds the interpolation's own uncertainty
    from scipy.interpolate import CubicSpline
    x = (0.0,) + crack.CRACK3D_A_OVER_D
    r = (0.0,) + tuple(p / q for p, q in zip(crack.CRACK3D_PERP_E_R3, crack.CRACK3D_PAR_E_R3))
    cubic = CubicSpline(x, r, bc_type='natural')
    for a_d in (0.05, 0.15, 0.25, 0.35, 0.45):
        assert crack.perpendicular_ratio(a_d) == pytest.approx(float(cubic(a_d)), rel=0.02)
    for a_d, ratio in zip(x, r):
        assert crack.perpendicular_ratio(a_d) == pytest.approx(ratio, rel=1e-12, abs=1e-15)


def test_3d_free_segment_end_effect_decreases_with_length():
    # a free-end segment shorter than ~2 D is softer than the far field (the end tractions sit
    # in the crack's near field); the added compliance falls with L towards the far field
    by = {(c['a_over_d'], c['l_over_d']): c for c in REF['cases']}
    for a_d in DEPTHS:
        for ax in ('x', 'y'):
            values = [by[(a_d, ld)][f'added_{ax}_e_r3'] for ld in (0.3, 1.0, 3.0)]
            assert values[0] > values[1] > 0.99 * values[2]


def test_ross_mayes_loss_on_our_element_has_ross_added_compliance():
    # ROSS's breathing Mayes element rebuilt as a loss on the paper rig's element 16 (open,
    # psi = pi): its pure-moment added compliance is ROSS's (stored oracle, other diameter
    # and length, so compared per 1/(E R^3) through the same reconstruction at this l/D)
    model = build_model(load_rig())
    segment = model.config.shaft.section_of(16)
    r = 0.5 * segment.outer_diameter_m
    material = model.config.materials[segment.material]
    length = model.element_length(16)
    section = model.element_section(16)
    intact = elements.shaft_element_stiffness(section, length)
    for a_d in (0.1, 0.3, 0.5):
        ross = cc.RossMayesCrack(model, 16, a_d)
        k = intact.copy()
        k[np.ix_(crack.LATERAL_LOCAL, crack.LATERAL_LOCAL)] -= ross.loss(math.pi)
        added = tuple(cc._tip_rotation(k, ax) - cc._tip_rotation(intact, ax)
                      for ax in ('par', 'perp'))
        expected = cc.ross_mayes_added_compliance(a_d, r, length, material.youngs_modulus_pa,
                                                  material.poisson_ratio)
        assert added == pytest.approx(expected, rel=1e-6)
        # closed at psi = 0; at psi = pi / 2 the planes swap their losses
        assert not np.any(ross.loss(0.0))
        half = ross.loss(0.5 * math.pi)
        dkx, dky = ross.tip_losses
        assert half[0, 0] == pytest.approx(0.5 * dky) and half[1, 1] == pytest.approx(0.5 * dkx)
