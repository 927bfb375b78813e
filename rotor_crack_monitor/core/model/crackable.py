# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Which shaft elements of a rig may hold a crack: the candidates a monitor watches."""

# Which elements a crack may be looked for in: the whole shaft, or the span between the
# outermost bearings (where a rotor carries its bending moments and its impellers)
SPANS = ('shaft', 'between_bearings')


def crackable_elements(rig, span: str = 'shaft') -> tuple[int, ...]:
    """
    Return the elements (1-based) a crack may be in: those of solid shaft sections.

    `crack_stiffness` refuses a crack in a hollow section (its crack model is that of a solid
    circle), so no observer looks for one there. `span` 'shaft' keeps every solid element
    (the paper rig's 1..31); 'between_bearings' only those between the lowest and highest
    bearing node (element e joins nodes e and e + 1).
    """
    if span not in SPANS:
        raise ValueError(f'span {span!r}: use one of {", ".join(SPANS)}')
    shaft = rig.shaft
    first, last = 1, shaft.n_elements
    if span == 'between_bearings':
        nodes = [b.node for b in rig.bearings]
        first, last = min(nodes), max(nodes) - 1
    return tuple(e for e in range(first, last + 1) if shaft.section_of(e).is_solid)
