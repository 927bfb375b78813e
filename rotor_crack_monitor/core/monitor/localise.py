# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Crack localisation from the bank's indicators (paper section 6, Figs 14-15).

A localiser maps one window's `Indicators` (one value per candidate node) and the detector's
verdict to a `Location`. The interface is the `Localiser` protocol (`locate(indicators,
detected) -> Location`); `PaperLocaliser` is the paper's rule: the candidate with the largest
|mean| and std of x_hat_a is the cracked one.

Candidates are nodes q (Kf acts at node q); the paper reads observer q as "element q" (its
q = 16 is "the cracked element" 16). Decision: candidate node q is reported as element q,
the element whose left node is q, and the axial position is that of node q [m].
"""

from dataclasses import dataclass
from dataclasses import field
import typing

import numpy as np

from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
from rotor_crack_monitor.core.monitor.location import Location

METHODS = ('matched', 'paper')
SCORES = ('x_mean_sigma', 'x_mean', 'x_sigma', 'v_mean_sigma', 'v_mean', 'v_sigma')


@dataclass(frozen=True)
class LocaliserSettings:
    """Which localiser, and the settings of the paper's localiser."""

    method: str = field(default='matched', metadata={
        'doc': "'matched' (core.monitor.localise_matched: the element whose crack load explains "
               "the bank's 2X/3X best) or 'paper' (largest indicator over the bank, Figs 14-15)"})
    score: str = field(default='x_mean_sigma', metadata={
        'doc': "indicator ranked: 'x_mean_sigma' (mean of the normalised |mean| and std of "
               "x_hat_a), 'x_mean', 'x_sigma', or the same for v_hat_a"})
    ambiguity_ratio: float = field(default=0.9, metadata={
        'min': 0.0, 'max': 1.0,
        'doc': 'candidates scoring at least this fraction of the top score are ambiguous [-]'})

    def __post_init__(self):
        """Check the ranges and the method and score names."""
        check_fields(self)
        if self.method not in METHODS:
            raise ValueError(f'method {self.method!r}: use one of {METHODS}')
        if self.score not in SCORES:
            raise ValueError(f'score {self.score!r}: use one of {SCORES}')


class Localiser(typing.Protocol):
    """Interface of a localiser."""

    def locate(self, indicators: Indicators, detected: bool) -> Location:
        """Locate the crack from one window's indicators."""


def _normalised(values) -> np.ndarray:
    v = np.abs(np.asarray(values, dtype=float))
    s = v.sum()
    return v / s if s > 0 else np.full(v.shape, 1.0 / v.size)


class PaperLocaliser:
    """The paper's rule: the largest |mean| / std of the auxiliary estimate over the bank."""

    def __init__(self, candidates, node_positions_m, settings: LocaliserSettings = None):
        """
        Bind to the bank's candidates.

        :param candidates: (c,) node numbers (1-based).
        :param node_positions_m: (n_nodes,) axial position of every node [m].
        """
        self.candidates = np.asarray(candidates, dtype=int)
        self.positions = np.asarray(node_positions_m, dtype=float)[self.candidates - 1]
        self.settings = LocaliserSettings() if settings is None else settings

    def scores(self, ind: Indicators) -> np.ndarray:
        """Scores (c,) summing to one."""
        var, _sep, kind = self.settings.score.partition('_')
        mean = ind.abs_mean_x if var == 'x' else ind.abs_mean_v
        std = ind.std_x if var == 'x' else ind.std_v
        if kind == 'mean':
            return _normalised(mean)
        if kind == 'sigma':
            return _normalised(std)
        return _normalised(0.5 * (_normalised(mean) + _normalised(std)))

    def locate(self, indicators: Indicators, detected: bool) -> Location:
        """Locate from one window (module docstring for the numbering)."""
        s = self.scores(indicators)
        top = int(np.argmax(s))
        far = np.abs(self.candidates - self.candidates[top]) > 1
        rival = float(s[far].max()) if far.any() else 0.0
        close = s >= self.settings.ambiguity_ratio * s[top]
        amb = tuple(int(q) for q in self.candidates[far & close])
        conf = 0.0 if amb else float((s[top] - rival) / s[top]) if s[top] > 0 else 0.0
        top_el = int(self.candidates[top])
        return Location(element=top_el if detected else None,
                        position_m=float(self.positions[top]) if detected else float('nan'),
                        candidates=self.candidates.copy(), scores=s, confidence=conf,
                        detected=bool(detected), ambiguous=amb, top_element=top_el)


def build_localiser(model, bank, settings: LocaliserSettings, probe_noise_m: float,
                    window_samples: int, speed_rad_s: float = None, elements=None):
    """
    Return the localiser chosen by `settings.method` for an `ObserverBank`.

    Parameters
    ----------
    model : RotorModel
        The rig model the bank was designed on.
    bank : ObserverBank
        Its candidates and designs.
    settings : LocaliserSettings
        `method` and the paper localiser's settings.
    probe_noise_m : float
        Probe noise standard deviation [m] the matched fit is weighted for.
    window_samples : int
        Samples per indicator window [-].
    speed_rad_s : float, optional
        Running speed [rad/s]; the observers' design speed by default.
    elements : sequence of int, optional
        Elements the matched localiser fits a crack in (`MatchedLocaliser`'s default).

    """
    if settings.method == 'paper':
        return PaperLocaliser(bank.candidates, model.node_positions_m, settings)
    return MatchedLocaliser(model, bank.designs,
                            settings=MatchedLocaliserSettings(probe_noise_m=probe_noise_m),
                            window_samples=window_samples, speed_rad_s=speed_rad_s,
                            elements=elements)
