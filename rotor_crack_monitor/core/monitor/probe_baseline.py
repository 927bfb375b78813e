# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The industry's baseline: 1X vector change and 2X amplitude at the probes vs a healthy reference.

Bently & Muszynska (and the practice that Saavedra & Cuitino's crack papers assume) watch the
probes' synchronous (1X) vector and the twice-running-speed (2X) amplitude against a baseline
taken on the healthy machine; a crack lowers the mean stiffness (the 1X vector moves) and
breathes (2X appears, strongest near half a critical speed). No model is used.

Per window of na samples the probe signals y1..y{2P} (P probe pairs) are fitted, like the
bank's x_hat_a, with c0 + sum_k Re(Y_k e^{i k phi}) (Hann-weighted, on the measured shaft angle,
`indicators.harmonic_fit`). Under white probe noise of standard deviation sigma_n [m] each
Re Y_k, Im Y_k has the variance s^2 = 2 sum w^2 / (sum w)^2 sigma_n^2 (3 sigma_n^2 / na for
Hann). Statistics, in units of that variance:

- ``t1x`` = sum_p |Y1_p - Y1_p,ref|^2 / s^2: the 1X vector change, chi-square with 4P degrees
  of freedom on the healthy machine (12 for the paper rig's three pairs);
- ``t2x`` = sum_p |Y2_p - Y2_p,ref|^2 / s^2: the 2X content (4P degrees of freedom);
- ``total`` = t1x + t2x (8P degrees of freedom), the baseline's detection statistic.

Localisation "where it can": the probe pair whose 2X change carries the most energy is the
nearest to the crack; the located element is the one whose left node is that probe's node
(the paper localiser's node-q-is-element-q convention; the last node maps to the last
element). Scores are the probe pairs' shares of the 2X change energy put on those elements
(zero elsewhere, summing to one); confidence is the top share; the other probe elements whose
share is at least `ambiguity_ratio` times the top's are the ambiguous set. P probe pairs
can name P elements at best: this is what a model-free 2X watch can say about position.

Decision: the reference is the healthy machine's coefficients at the same speed, averaged to
negligible noise (a long healthy record); its own noise is not added.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.monitor.indicators import hann
from rotor_crack_monitor.core.monitor.indicators import harmonic_fit
from rotor_crack_monitor.core.monitor.location import Location


@dataclass(frozen=True)
class BaselineSettings:
    """Settings of the 1X / 2X probe baseline."""

    probe_noise_m: float = field(default=1e-7, metadata={
        'min': 0.0, 'doc': 'standard deviation of the white noise of each probe [m]'})
    false_alarm_rate: float = field(default=1e-3, metadata={
        'min': 1e-12, 'max': 0.5, 'doc': 'false-alarm probability per window [-]'})
    ambiguity_ratio: float = field(default=0.5, metadata={
        'min': 0.0, 'max': 1.0,
        'doc': 'probe elements whose 2X-change share is at least this fraction of the top '
               'are ambiguous [-]'})

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)


def probe_coefficients(probes_m: np.ndarray, angle_rad: np.ndarray,
                       n_harmonics: int = 2) -> np.ndarray:
    """
    Fit the probe harmonics of one window: (2P, n_harmonics) complex Y_k [m], k = 1..H.

    :param probes_m: (n, 2P) probe signals y1..y{2P} of P probe pairs [m].
    :param angle_rad: (n,) measured shaft angle [rad].
    """
    _offset, coef = harmonic_fit(np.asarray(probes_m, float), angle_rad, n_harmonics)
    return coef


def coefficient_variance(n_samples: int, noise_m: float) -> float:
    """Return the variance of Re Y_k (= Im Y_k) under white probe noise [m^2]."""
    w = hann(int(n_samples))
    return float(2.0 * np.sum(w ** 2) / np.sum(w) ** 2 * noise_m ** 2)


class ProbeBaseline:
    """
    1X vector change and 2X amplitude at the probes against a healthy reference.

    `statistics(coef) -> dict`, `detect(coef) -> (bool, total)`, `locate(coef, detected) ->
    Location` (the `Localiser` protocol takes `Indicators`; this one takes the probe
    coefficients, because it never sees the observers).
    """

    def __init__(self, probe_nodes, n_elements: int, node_positions_m,
                 settings: BaselineSettings = None, window_samples: int = 2000):
        """
        Bind to the probe layout.

        :param probe_nodes: (P,) node numbers of the P >= 1 probe pairs (y1 y2 | y3 y4 | ...;
            the paper rig's three: y1 y2 | y3 y4 | y5 y6).
        :param n_elements: elements of the shaft [-].
        :param node_positions_m: (n_elements + 1,) axial node positions [m].
        :param window_samples: na of the windows [-].
        """
        self.settings = BaselineSettings() if settings is None else settings
        self.probe_nodes = np.asarray(probe_nodes, dtype=int)
        self.elements = np.arange(1, int(n_elements) + 1)
        pos = np.asarray(node_positions_m, dtype=float)
        self.positions = 0.5 * (pos[:-1] + pos[1:])
        self.probe_elements = np.minimum(self.probe_nodes, int(n_elements))
        self.variance = coefficient_variance(window_samples, self.settings.probe_noise_m)
        if self.probe_nodes.ndim != 1 or self.probe_nodes.size < 1:
            raise ValueError(f'probe_nodes: one node per probe pair (>= 1), got {probe_nodes!r}')
        n_probes = 2 * self.probe_nodes.size
        self.reference = np.zeros((n_probes, 2), dtype=complex)
        from scipy import special   # here: thresholds only (0.03 s of import the start-up skips)

        # t1x + t2x: Re and Im of 1X and 2X at each probe
        self.threshold = float(special.chdtri(4 * n_probes, self.settings.false_alarm_rate))

    def calibrate(self, healthy_coef: np.ndarray):
        """Take the healthy machine's (2P, >= 2) coefficients as the reference."""
        self.reference = np.asarray(healthy_coef)[:, :2].astype(complex).copy()

    def change(self, coef: np.ndarray) -> np.ndarray:
        """Return the 1X and 2X changes against the reference, (2P, 2) complex [m]."""
        return np.asarray(coef)[:, :2] - self.reference

    def statistics(self, coef: np.ndarray) -> dict:
        """Return t1x, t2x and total [-] (module docstring)."""
        d = np.abs(self.change(coef)) ** 2 / self.variance
        t1, t2 = float(d[:, 0].sum()), float(d[:, 1].sum())
        return {'t1x': t1, 't2x': t2, 'total': t1 + t2}

    def detect(self, coef: np.ndarray):
        """Return (detected bool, total statistic [-])."""
        total = self.statistics(coef)['total']
        return bool(total > self.threshold), total

    def locate(self, coef: np.ndarray, detected: bool) -> Location:
        """Locate at the probe pair with the largest 2X change (module docstring)."""
        d2 = np.abs(self.change(coef)[:, 1]) ** 2
        energy = d2.reshape(-1, 2).sum(axis=1)                  # per probe pair
        share = energy / energy.sum() if energy.sum() > 0 else np.full(energy.size,
                                                                       1.0 / energy.size)
        scores = np.zeros(self.elements.size)
        np.add.at(scores, self.probe_elements - 1, share)
        top = int(np.argmax(share))
        top_el = int(self.probe_elements[top])
        others = [j for j in range(share.size) if j != top
                  and abs(int(self.probe_elements[j]) - top_el) > 1
                  and share[j] >= self.settings.ambiguity_ratio * share[top]]
        amb = tuple(int(self.probe_elements[j]) for j in others)
        return Location(element=top_el if detected else None,
                        position_m=float(self.positions[top_el - 1]) if detected
                        else float('nan'),
                        candidates=self.elements.copy(), scores=scores,
                        confidence=float(share[top]), detected=bool(detected), ambiguous=amb,
                        top_element=top_el)
