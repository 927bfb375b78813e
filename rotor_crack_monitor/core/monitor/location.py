# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The result of a localiser: located element, position, scores, confidence."""

from dataclasses import dataclass
import typing

import numpy as np


@dataclass
class Location:
    """
    A localisation result.

    Attributes
    ----------
    element : located element number (1-based), None when nothing is detected
    position_m : axial position [m] of the located candidate node (nan when None)
    candidates : (c,) candidate node numbers
    scores : (c,) non-negative scores summing to one
    confidence : (top - best separable) / top [-], 0 when ambiguous, 1 when alone
    detected : the detector's verdict
    ambiguous : elements more than one element from the top scoring within ambiguity_ratio
        of the top (empty when the top is separable)
    top_element : best-scoring element whether or not detected

    """

    element: typing.Optional[int]
    position_m: float
    candidates: np.ndarray
    scores: np.ndarray
    confidence: float
    detected: bool
    ambiguous: tuple
    top_element: int

    def as_dict(self) -> dict:
        """Plain types for JSON."""
        return {'located_element': self.element, 'position_m': self.position_m,
                'detected': self.detected, 'scores': np.asarray(self.scores).tolist(),
                'candidates': np.asarray(self.candidates).tolist(),
                'confidence': self.confidence, 'ambiguous': list(self.ambiguous),
                'top_element': self.top_element}
