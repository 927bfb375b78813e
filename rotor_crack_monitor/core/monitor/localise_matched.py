# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Matched-field crack localiser: which element's crack force explains the 2X and 3X best.

A breathing crack in element e enters the equations of motion of the intact rotor as the
force f(t) = -dK_e(t) q(t) on the 8 lateral DOFs of element e (nodes e, e + 1). This is exact,
not a first-order approximation: M q'' + D q' + K q = F_known + f(t). Because dK_e(t) is an
element stiffness it annihilates the element's rigid-body motions (R), so f is
self-equilibrated, R' f = 0: per bending plane 4 loads minus 2 equilibrium conditions leaves
2 unknowns (4 complex unknowns in all at each harmonic, `force_model='equilibrated'`).
The intact linear rotor forced at 0X and 1X has no 2X / 3X, so the k Omega coefficients of
the probes are y_k = H(k Omega) B_e F_k, H the full model's lateral receptance (2P, 8) and
F_k the unknown complex amplitudes. Observer q is a linear filter of the probes (the known
inputs, gravity, unbalance and the AMB force carry no 2X / 3X), so the bank's coefficients
are C_k = G_k y_k with G_k (c, 2P) the discrete observers' transfer probe -> x_hat_a at
theta = k Omega dt (the same transfer the detector's noise variance uses); 2P probes of P
probe pairs (six on the paper rig).

Predictions P_k,e = G_k H(k Omega) B_e (c, n_u) are precomputed for every element and
harmonic. For each element the F_k are fitted by generalised least squares. The covariance of
C_k under white probe noise of standard deviation sigma_n is s^2 G_k G_k^H with
s^2 = 2 sum w^2 / (sum w)^2 sigma_n^2 (Hann weights, `indicators._coef_variance`); it has rank
2P, so the fit is whitened with W_k = pinv(G_k), which maps the bank back to the probe
coefficients: chi2_e = sum_k |W_k (C_k - P_k,e F_k)|^2 / s^2 (Re and Im each of variance s^2).
Scores are the Gaussian likelihoods exp(-chi2_e / 2) normalised over the elements (a
softmax of -chi2 / 2, i.e. equal priors); confidence is the posterior mass within one element
of the top (the probability that the answer is within one element); the ambiguous set is the
elements more than one element from the top whose likelihood is at least
`ambiguity_likelihood_ratio` times the top's.

Model error (`model_error`, gamma): the predictions come from the nominal model, the rig
differs (bearing stiffness, speed), so even the true element leaves a residual that grows
with the signal, ~ f |y_k|^2 (f ~ 1e-4..1e-3 measured for +10 % bearing stiffness and +0.5 %
speed, `docs/localisation.md`). Without a term for it the likelihoods of strong signals are
exp(-huge) apart and the localiser is confidently wrong where the model error exceeds the
elements' difference (2X at half the first critical). Decision: each probe coefficient of
harmonic k gets the variance s^2 + gamma^2 |y_k|^2 / 2P, gamma = 0.05 by default (measured on
the localisation benchmark: confidence calibrated, no confident wrong answers at 18.5 Hz;
0.02 gives the same accuracy and slightly over-confident answers).

Detection (`detection_statistic`): the generalised likelihood ratio of the best element's
load against no load, max_e (chi2_0 - chi2_e), on the same probe coefficients; measured on the
benchmark it detects more at the same false-alarm rate than the bank's 2X..4X chi-square.

1X (`harmonics` including 1): the crack's mean stiffness loss moves the 1X vector with the
same load pattern; the 1X of the healthy machine (unbalance response) must then be removed
by `calibrate` with a healthy window at the same speed, like the industry baseline's
reference. Not the default: the monitor does not require a healthy reference.

Decisions:

- candidates are elements 1..n_elements (not the bank's nodes); position_m is the element
  midpoint [m];
- `confidence` is the posterior probability of the top element and its neighbours (the
  benchmark's within-one-element criterion), not the paper localiser's separation ratio;
- the reference (healthy) harmonics can be removed by `calibrate` like the detector's;
- the predictions are evaluated at one speed (the observers' design speed by default); the
  fit is only as good as the measured speed stays near it.

Force models (`force_model`): 'equilibrated' (4 unknowns, exact span of any element
stiffness change), 'node_force' (Fx, Fy at node e, 2 unknowns), 'two_node_force' (Fx, Fy at
nodes e and e + 1, 4 unknowns), 'moment_pair' (opposite moments about x and y at the two
nodes, 2 unknowns: a pure kink, the constant-bending-moment part of the equilibrated space).

Decision: the default is 'moment_pair'. The crack is a bending flexibility, so its load is
dominated by the constant-moment mode; with 2 unknowns per harmonic against 6 probes (the
paper rig; 2P - 2 in general) the fit keeps 4 complex residual degrees of freedom per
harmonic and separates the elements. Measured
on the rig (40 % crack, 2 s window, simulated): noise-free, 'moment_pair' locates all 31
elements exactly (confidence 1.00 for the detected 8..31), 'equilibrated' finds 9..31 but
with confidence 0.1-0.35 (4 unknowns fit almost anything), 'node_force' and
'two_node_force' fail (a single node force cannot represent a self-equilibrated load). With
probe noise 1.5e-6 m (~1 % of 1X) 'moment_pair' is within one element for every detected
crack (11..28), 'equilibrated' is not.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.analysis import frequency_response
from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.model.crackable import crackable_elements
from rotor_crack_monitor.core.monitor.indicators import hann
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.location import Location

FORCE_MODELS = ('equilibrated', 'node_force', 'two_node_force', 'moment_pair')


@dataclass(frozen=True)
class MatchedLocaliserSettings:
    """Settings of the matched-field localiser."""

    harmonics: tuple[int, ...] = field(default=(2, 3), metadata={
        'doc': 'harmonic orders k of x_hat_a fitted [-]'})
    force_model: str = field(default='moment_pair', metadata={
        'doc': "unknown crack load per element: 'equilibrated', 'node_force', "
               "'two_node_force' or 'moment_pair'"})
    probe_noise_m: float = field(default=1e-7, metadata={
        'min': 0.0, 'doc': 'standard deviation of the white noise of each probe [m]'})
    ambiguity_likelihood_ratio: float = field(default=0.1, metadata={
        'min': 0.0, 'max': 1.0,
        'doc': 'elements whose likelihood is at least this fraction of the top are ambiguous'})
    model_error: float = field(default=0.05, metadata={
        'min': 0.0,
        'doc': 'relative standard deviation of the predicted probe response (model error) '
               '[-]: adds model_error^2 |y_k|^2 / 2P (2P probes) to the variance of each probe '
               'coefficient of harmonic k'})

    def __post_init__(self):
        """Check the ranges and the force model."""
        check_fields(self)
        if self.force_model not in FORCE_MODELS:
            raise ValueError(f'force_model {self.force_model!r}: use one of {FORCE_MODELS}')


def element_load_basis(model, element: int, force_model: str = 'equilibrated') -> np.ndarray:
    """
    Load patterns B_e (n_dof, n_u) of a crack in `element` (1-based), see module docstring.

    Columns are orthonormal on the element's lateral DOFs [N per unit amplitude].
    """
    a, b = element, element + 1
    d = {(n, k): model.dof(n, k) for n in (a, b)
         for k in (elements.X, elements.Y, elements.ALPHA, elements.BETA)}
    n_dof = model.n_dof
    if force_model in ('node_force', 'two_node_force'):
        nodes = (a,) if force_model == 'node_force' else (a, b)
        cols = [(d[(n, k)],) for n in nodes for k in (elements.X, elements.Y)]
        out = np.zeros((n_dof, len(cols)))
        for j, (i,) in enumerate(cols):
            out[i, j] = 1.0
        return out
    if force_model == 'moment_pair':
        out = np.zeros((n_dof, 2))
        out[d[(a, elements.ALPHA)], 0], out[d[(b, elements.ALPHA)], 0] = 1.0, -1.0
        out[d[(a, elements.BETA)], 1], out[d[(b, elements.BETA)], 1] = 1.0, -1.0
        return out / np.sqrt(2.0)
    # self-equilibrated: orthogonal complement of the rigid-body motions of the element
    length = model.element_length(element)
    idx = [d[(n, k)] for n in (a, b)
           for k in (elements.X, elements.Y, elements.ALPHA, elements.BETA)]
    pos = {i: j for j, i in enumerate(idx)}
    rigid = np.zeros((8, 4))
    rigid[pos[d[(a, elements.X)]], 0] = rigid[pos[d[(b, elements.X)]], 0] = 1.0
    rigid[pos[d[(a, elements.Y)]], 1] = rigid[pos[d[(b, elements.Y)]], 1] = 1.0
    # x = s z, beta = +dx/dz = s; y = s z, alpha = -dy/dz = -s
    rigid[pos[d[(b, elements.X)]], 2] = length
    rigid[pos[d[(a, elements.BETA)]], 2] = rigid[pos[d[(b, elements.BETA)]], 2] = 1.0
    rigid[pos[d[(b, elements.Y)]], 3] = length
    rigid[pos[d[(a, elements.ALPHA)]], 3] = rigid[pos[d[(b, elements.ALPHA)]], 3] = -1.0
    u, _s, _vt = np.linalg.svd(rigid)
    out = np.zeros((n_dof, 4))
    out[idx] = u[:, 4:]
    return out


def observer_transfer(design, theta: float, columns: slice) -> np.ndarray:
    """
    Transfer (len(columns),) complex from inputs w[columns] to x_hat_a of one observer.

    H(z) = (zI - Phi)^-1 (Gamma0 + z Gamma1) of the discrete observer, the columns of its
    input w = [u (m), y (2P)] (m = `n_known_inputs`); theta [rad/sample].
    """
    n = design.phi.shape[0]
    zc = np.exp(1j * theta)
    g = design.gamma0[:, columns] + zc * design.gamma1[:, columns]
    return np.linalg.solve(zc * np.eye(n) - design.phi, g)[design.model.aux_index]


def observer_probe_transfer(design, theta: float) -> np.ndarray:
    """
    Transfer (2P,) complex from the 2P probes to x_hat_a of one discrete observer at theta.

    The probe columns m.. of w = [u (m), y (2P)] (m = `n_known_inputs`: columns 5..10 on the
    paper rig) in `observer_transfer`; theta [rad/sample].
    """
    return observer_transfer(design, theta, slice(design.model.n_known_inputs, None))


class MatchedLocaliser:
    """
    Locate the crack as the element whose self-equilibrated load best fits the 2X / 3X.

    `locate(indicators, detected) -> Location` (the `Localiser` protocol); `chi2(ind)` (n_el,);
    `calibrate(healthy)`. Attributes: `elements` (n_el,), `predictions` {k: (n_el, c, n_u)},
    `whitening` {k: (2P, c)}, `probe_predictions` {k: (n_el, 2P, n_u)} (2P probes).
    """

    def __init__(self, model, designs, node_positions_m=None,
                 settings: MatchedLocaliserSettings = None, window_samples: int = 2000,
                 speed_rad_s: float = None, elements=None):
        """
        Precompute the predicted bank response of every element at every harmonic.

        :param model: the full RotorModel (the rig's intact rotor).
        :param designs: one ObserverDesign per bank candidate (`ObserverBank.designs`), in the
            order of the Indicators' candidates.
        :param node_positions_m: (n_nodes,) [m]; model.node_positions_m by default.
        :param window_samples: na of the indicator windows (noise variance of the fit).
        :param speed_rad_s: Omega [rad/s]; the designs' speed by default.
        :param elements: the elements (1-based) a crack is fitted in; by default those a
            crack can be in (`core.model.crackable.crackable_elements`: the solid ones;
            paper rig 1..31).
        """
        self.settings = MatchedLocaliserSettings() if settings is None else settings
        self.designs = list(designs)
        self.model = model
        pos = model.node_positions_m if node_positions_m is None else node_positions_m
        pos = np.asarray(pos, dtype=float)
        if elements is None:
            elements = (crackable_elements(model.config) if getattr(model, 'config', None)
                        is not None else range(1, pos.size))
        self.elements = np.array([int(e) for e in elements])
        if self.elements.size == 0 or not np.all((self.elements >= 1)
                                                 & (self.elements < pos.size)):
            raise ValueError(f'elements {self.elements.tolist()}: need element numbers '
                             f'1..{pos.size - 1}')
        n_el = self.elements.size
        self.positions = 0.5 * (pos[:-1] + pos[1:])[self.elements - 1]
        if speed_rad_s is None:
            speed_rad_s = self.designs[0].model.speed_rad_s
        self.speed_rad_s = float(speed_rad_s)
        dt = self.designs[0].sample_period_s
        w = hann(int(window_samples))
        self.coef_variance = float(2.0 * np.sum(w ** 2) / np.sum(w) ** 2
                                   * self.settings.probe_noise_m ** 2)   # [m^2]
        self.orders = tuple(int(k) for k in self.settings.harmonics)
        bases = np.stack([element_load_basis(model, int(e), self.settings.force_model)
                          for e in self.elements])                     # (n_el, n_dof, n_u)
        self._n_u = bases.shape[2]
        self._big_b = bases.transpose(1, 0, 2).reshape(model.n_dof, n_el * self._n_u)
        self.probe_predictions = self.probe_predictions_at(self.speed_rad_s)
        self.predictions, self.whitening = {}, {}
        self._gain, self._pinv = {}, {}
        for k in self.orders:
            g = np.stack([observer_probe_transfer(d, k * self.speed_rad_s * dt)
                          for d in self.designs])                      # (c, 2P)
            hp = self.probe_predictions[k]
            self._gain[k] = g
            self.whitening[k] = np.linalg.pinv(g)
            self.predictions[k] = np.einsum('cp,epu->ecu', g, hp)
            self._pinv[k] = np.linalg.pinv(hp)                          # (n_el, n_u, 2P)
        self.reference = {k: np.zeros(len(self.designs), dtype=complex) for k in self.orders}

    def probe_predictions_at(self, speed_rad_s: float) -> dict:
        """
        Probe response {k: (n_el, 2P, n_u) complex [m/N]} to each element's load at k Omega.

        The rotor's frequency response (gyroscopics at `speed_rad_s` [rad/s]), independent of
        the observers: a speed-varying monitor evaluates it at each window's speed.
        """
        n_el = self.elements.size
        out = {}
        for k in self.orders:
            h = frequency_response(self.model, [k * speed_rad_s / (2.0 * np.pi)], self._big_b,
                                   self.model.probe_selection, speed_rad_s)[0]
            out[k] = h.reshape(-1, n_el, self._n_u).transpose(1, 0, 2)   # (n_el, 2P, n_u)
        return out

    def _coefficients(self, ind: Indicators, k: int) -> np.ndarray:
        if k > ind.harmonics_x.shape[1]:
            raise ValueError(f'localiser needs harmonic {k}X, the indicators hold '
                             f'{ind.harmonics_x.shape[1]}')
        return ind.harmonics_x[:, k - 1] - self.reference[k]

    def calibrate(self, healthy: Indicators):
        """Take a healthy window's 2X / 3X as the reference subtracted before fitting."""
        self.reference = {k: self._coefficients(healthy, k) + self.reference[k]
                          for k in self.orders}

    def fit(self, ind: Indicators):
        """
        Fit every element: (chi2 (n_el,) [-], amplitudes {k: (n_el, n_u) complex [N]}).

        chi2 is in units of the noise variance (module docstring); with probe_noise_m = 0 it
        is the raw squared residual [m^2].
        """
        s2 = self.coef_variance if self.coef_variance > 0 else 1.0
        chi2 = np.zeros(self.elements.size)
        amps = {}
        for k in self.orders:
            y = self.probe_coefficients(ind, k)                         # (2P,) probe coefs
            a = self.probe_predictions[k]                               # (n_el, 2P, n_u)
            f = np.einsum('eup,p->eu', self._pinv[k], y)
            r = y[None, :] - np.einsum('epu,eu->ep', a, f)
            var = s2 + self.settings.model_error ** 2 * float(np.sum(np.abs(y) ** 2)) / y.size
            chi2 += np.sum(np.abs(r) ** 2, axis=1) / var
            amps[k] = f
        return chi2, amps

    def probe_coefficients(self, ind: Indicators, k: int) -> np.ndarray:
        """Return the probe coefficients (2P,) complex [m] of harmonic k behind the bank's."""
        return self.whitening[k] @ self._coefficients(ind, k)

    def detection_statistic(self, ind: Indicators) -> float:
        """
        Return the generalised likelihood ratio max_e (chi2_0 - chi2_e) [-] of a crack load.

        chi2_0 is the zero-load chi-square (the probe 2X / 3X energy over the noise variance);
        the model-error term is left out (under the healthy hypothesis y = 0). Healthy: the
        maximum over the elements of chi-square variables with 2 n_u len(harmonics) degrees
        of freedom.
        """
        s2 = self.coef_variance if self.coef_variance > 0 else 1.0
        best = np.zeros(self.elements.size)
        for k in self.orders:
            y = self.probe_coefficients(ind, k)
            proj = np.einsum('epu,eu->ep', self.probe_predictions[k],
                             np.einsum('eup,p->eu', self._pinv[k], y))
            best += np.sum(np.abs(proj) ** 2, axis=1) / s2
        return float(best.max())

    def chi2(self, ind: Indicators) -> np.ndarray:
        """Residual chi-square (n_el,) of each element's fit [-]."""
        return self.fit(ind)[0]

    def locate(self, indicators: Indicators, detected: bool) -> Location:
        """Locate from one window (module docstring for scores, confidence, ambiguity)."""
        return self.location_from_chi2(self.chi2(indicators), detected)

    def location_from_chi2(self, chi2: np.ndarray, detected: bool) -> Location:
        """Return the `Location` of residual chi-squares (n_el,) [-] (module docstring)."""
        loglik = -0.5 * (chi2 - chi2.min())
        lik = np.exp(loglik)
        s = lik / lik.sum()
        top = int(np.argmax(s))
        far = np.abs(self.elements - self.elements[top]) > 1
        close = lik >= self.settings.ambiguity_likelihood_ratio * lik[top]
        amb = tuple(int(e) for e in self.elements[far & close])
        top_el = int(self.elements[top])
        conf = float(s[~far].sum())
        return Location(element=top_el if detected else None,
                        position_m=float(self.positions[top]) if detected else float('nan'),
                        candidates=self.elements.copy(), scores=s, confidence=conf,
                        detected=bool(detected), ambiguous=amb, top_element=top_el)
