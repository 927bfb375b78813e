# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Which elements this sensor layout can tell apart: separation of the predicted crack responses.

The matched localiser (`core.monitor.localise_matched`) explains the probe coefficients y_k (2P,)
complex of harmonic k (2P probes of P probe pairs, six on the paper rig) by
y_k = A_e,k F_k + noise, A_e,k = H(k Omega) B_e (2P, n_u) the probe
response to the crack load basis of element e and F_k unknown. Under white probe noise the
coefficients have the variance s^2 per real part (`coef_variance`), so for a true crack in
element e with noise-free coefficients y the expected chi-square of candidate e' is

    E chi2_e' = dof + lambda_e',     lambda_e' = sum_k |P_perp(e',k) y_k|^2 / s^2

(P_perp the projector off span A_e',k; dof = 2 (2P - n_u) per harmonic, the same for every
candidate). The candidates are separated by the noncentralities alone: the expected
log-likelihood gap between e' and the true e is (lambda_e' - lambda_e) / 2. lambda_e is 0
without model error and grows like (model error)^2 |y|^2 / s^2 with it, so a rival e' is
only beaten when its unexplained fraction exceeds the true element's.

`principal_fractions` is the load-independent version: for each pair (e, e') and harmonic the
smallest and largest fraction |P_perp(e') A_e F|^2 / |A_e F|^2 over the loads F (the squared
sines of the principal angles between the response subspaces). With signal-to-noise ratio
snr = |y|^2 / s^2 a pair is separated in the worst case when fraction_min * snr exceeds the
required gap, and never when the fraction is below the model error's floor.

Decision: 'distinguishable' (`ambiguity_sets`) uses an expected log-likelihood gap of
ln(1 / ambiguity_likelihood_ratio) (the matched localiser's ambiguity rule, 0.1 -> 2.3, i.e.
a chi-square gap of 4.6) on top of the model-error floor fraction_min > model_error^2.
"""

import numpy as np


def _orth(a: np.ndarray) -> np.ndarray:
    """Orthonormal basis (2P, r) of the column space of a (2P, n_u)."""
    u, s, _vt = np.linalg.svd(a, full_matrices=False)
    r = int(np.sum(s > s.max() * 1e-10)) if s.size and s.max() > 0 else 0
    return u[:, :r]


def principal_fractions(probe_predictions: dict) -> dict:
    """
    Return {k: (n_el, n_el, 2)} the least and largest unexplained fraction [-] per pair.

    :param probe_predictions: {k: (n_el, 2P, n_u) complex} probe responses A_e,k to the load
        basis (`MatchedLocaliser.probe_predictions`). Entry [e, e', 0] is
        min_F |P_perp(e') A_e F|^2 / |A_e F|^2, [e, e', 1] the max; the diagonal is 0.
    """
    out = {}
    for k, a in probe_predictions.items():
        q = [_orth(ae) for ae in a]
        n_el = len(q)
        frac = np.zeros((n_el, n_el, 2))
        for i in range(n_el):
            for j in range(n_el):
                if i == j:
                    continue
                pq = q[i] - q[j] @ (q[j].conj().T @ q[i])   # P_perp(j) Q_i
                ev = np.linalg.eigvalsh(pq.conj().T @ pq)
                frac[i, j] = (max(ev.min(), 0.0), min(ev.max(), 1.0))
        out[k] = frac
    return out


def noncentralities(probe_predictions: dict, probe_coefficients: dict,
                    variance_m2: float) -> np.ndarray:
    """
    Return lambda (n_el,) [-]: each candidate's unexplained energy of y over the noise variance.

    :param probe_coefficients: {k: (2P,) complex [m]} noise-free probe coefficients y_k.
    :param variance_m2: s^2, variance of Re y_k [m^2].
    """
    lam = None
    for k, a in probe_predictions.items():
        y = np.asarray(probe_coefficients[k])
        f = np.einsum('eup,p->eu', np.linalg.pinv(a), y)
        r = y[None, :] - np.einsum('epu,eu->ep', a, f)
        part = np.sum(np.abs(r) ** 2, axis=1) / variance_m2
        lam = part if lam is None else lam + part
    return lam


def separation_margin(lam: np.ndarray, element: int, exclude: int = 1, elements=None):
    """
    Return (margin [-], rival element) for a crack in `element` (1-based).

    margin = min over |e' - element| > exclude of lambda_e' - lambda_element: the expected
    chi-square gap to the best rival further than `exclude` elements away (negative: the
    rival is expected to fit better). `elements` (len(lam),) are the elements `lam` is over
    (the matched localiser's), 1..len(lam) by default.
    """
    lam = np.asarray(lam, float)
    el = np.arange(1, lam.size + 1) if elements is None else np.asarray(elements, int)
    far = np.abs(el - element) > exclude
    j = int(np.argmin(np.where(far, lam, np.inf)))
    return float(lam[j] - lam[int(np.flatnonzero(el == element)[0])]), int(el[j])


def ambiguity_sets(fractions: dict, snr: float, model_error: float = 0.0,
                   likelihood_ratio: float = 0.1, exclude: int = 1) -> list:
    """
    Return, per element, the elements (> exclude away) it cannot be told apart from [-].

    Worst case over the load direction and summed over the harmonics with equal shares of the
    signal: a rival e' is indistinguishable from e when the least unexplained fraction times
    snr stays below 2 ln(1 / likelihood_ratio), or below the model-error floor
    model_error^2. `fractions` as from `principal_fractions`; snr = |y|^2 / s^2 [-].
    """
    ks = sorted(fractions)
    fmin = np.mean([fractions[k][:, :, 0] for k in ks], axis=0)
    n_el = fmin.shape[0]
    gap = 2.0 * np.log(1.0 / likelihood_ratio)
    out = []
    for i in range(n_el):
        bad = [j + 1 for j in range(n_el) if abs(j - i) > exclude
               and (fmin[i, j] * snr < gap or fmin[i, j] <= model_error ** 2)]
        out.append(tuple(bad))
    return out


def required_snr(fractions: dict, likelihood_ratio: float = 0.1, exclude: int = 1) -> np.ndarray:
    """
    Return (n_el,) the snr = |y|^2 / s^2 [-] at which each element is separated from all.

    Worst case over the load direction (as `ambiguity_sets`, without model error); inf where
    some rival explains the element's response exactly.
    """
    ks = sorted(fractions)
    fmin = np.mean([fractions[k][:, :, 0] for k in ks], axis=0)
    n_el = fmin.shape[0]
    gap = 2.0 * np.log(1.0 / likelihood_ratio)
    out = np.empty(n_el)
    for i in range(n_el):
        far = [j for j in range(n_el) if abs(j - i) > exclude]
        worst = min(fmin[i, j] for j in far)
        out[i] = gap / worst if worst > 0 else np.inf
    return out
