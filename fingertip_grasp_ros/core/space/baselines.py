"""Baseline searches for the evaluation, on the same objective and budget as Algorithm 1.

* :func:`flat_search`: the stochastic hill climbing of Algorithm 1 over level 0 only (the
  fingertip units themselves, neighbour moves among their siblings and cousins), no hierarchy.
* :func:`random_search`: uniform random triples of distinct units.

Both stop when ``budget`` distinct objective evaluations have been made (the objective's
memo counts), and return the best hypothesis seen (:func:`.search.improves`), as a
:class:`~fingertip_grasp_ros.core.space.search.SearchResult`.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.space.search import (
    GraspObjective, SearchResult, accept_move, improves)


def _start(objective: GraspObjective, rng) -> tuple:
    units = len(objective.hierarchy.space)
    if units < 3:
        raise ValueError(f'a 3-finger grasp needs at least 3 fingertip units, the space has '
                         f'{units}')
    return tuple(int(c) for c in rng.choice(units, 3, replace=False))


def flat_search(objective: GraspObjective, rng: np.random.Generator, budget: int,
                exclude=frozenset()) -> SearchResult:
    """Hill climbing with Eq. 6 acceptance over level 0, for ``budget`` evaluations; the best
    hypothesis not in ``exclude`` (see :func:`.search.multilevel_search`)."""
    layer = objective.hierarchy.levels[0]
    start_count = objective.evaluations
    current = _start(objective, rng)
    value = objective(0, current)
    best, trace = None, []
    steps = 0
    while objective.evaluations - start_count < budget and steps < 50 * budget:
        steps += 1
        finger = int(rng.integers(3))
        neighbours = layer.neighbours_of(current[finger])
        if len(neighbours) == 0:
            current = _start(objective, rng)  # an isolated unit: restart elsewhere
            value = objective(0, current)
        else:
            move = int(neighbours[rng.integers(len(neighbours))])
            if move in current:
                continue
            candidate = current[:finger] + (move,) + current[finger + 1:]
            candidate_value = objective(0, candidate)
            if accept_move(value.psi, candidate_value.psi, objective.config.temperature, rng):
                current, value = candidate, candidate_value
        trace.append((0, value.psi, value.quality, value.residual))
        if current not in exclude and improves(value, None if best is None else best[1]):
            best = (current, value)
    best = best or (current, value)
    return SearchResult(best[0], best[1], trace, objective.evaluations)


def random_search(objective: GraspObjective, rng: np.random.Generator, budget: int,
                  exclude=frozenset()) -> SearchResult:
    """The best of uniformly random distinct triples not in ``exclude``, for ``budget``
    evaluations."""
    start_count = objective.evaluations
    best, trace, draws = None, [], 0
    while objective.evaluations - start_count < budget and draws < 50 * budget:
        draws += 1
        cells = _start(objective, rng)
        value = objective(0, cells)
        if cells not in exclude and improves(value, None if best is None else best[1]):
            best = (cells, value)
        if best is not None:
            trace.append((0, best[1].psi, best[1].quality, best[1].residual))
    best = best or (cells, value)
    return SearchResult(best[0], best[1], trace, objective.evaluations)
