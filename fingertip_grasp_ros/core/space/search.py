"""Algorithm 1: multilevel refinement with stochastic hill climbing (paper Sec. IV-C).

A grasp hypothesis is one cell per finger at one level of the hierarchy (fingers 1, 2, 3 in
order; the three fingers share the hierarchy of the one object). Starting from a random
hypothesis at the coarsest level below the root, each level is refined for ``max_iterations``
steps: a random finger's cell is replaced by a random graph neighbour (sibling or cousin) and
the move is accepted with Pr = 1 / (1 + exp((Psi(C) - Psi(C')) / T)) (Eq. 6). Then the search
descends: the next finer hypothesis is the best combination of the current cells' children
(extension). Two fingers never share a cell. The objective is Psi = Q + beta R (Eq. 1), with Q
the L1 quality of the cells' representatives (inward normals = minus their outward normals)
and R the reachability residual.

T is not given by the paper; our default 0.01 is about a tenth of a typical good Q, so a move
that loses 0.01 of Psi is still taken one time in four.

Our extension (``clearance_weight``; 0 gives the paper's objective): Psi = Q + beta R - gamma D,
where D (metres) is how deep the object reaches into the palm region when the hand of a nearby
reachability sample is aligned onto the contacts (:mod:`~fingertip_grasp_ros.core.hand.clearance`).
Of the ``clearance_candidates`` nearest samples, the one with the smallest -beta R + gamma D is
taken, and realisation starts from it. Without it most hypotheses of wide, high-Q grasps on a
hand-sized object need the palm inside the object and fail in realisation.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.hand.clearance import align_pads, palm_height, palm_intrusion
from fingertip_grasp_ros.core.hand.finger_corners import finger_corners, lowest_corner_height
from fingertip_grasp_ros.core.space.hierarchy import FingertipHierarchy
from fingertip_grasp_ros.core.grasp.quality import (
    DEGENERATE_TOLERANCE, contact_wrenches, quality_of_wrenches, quality_upper_bound)
from fingertip_grasp_ros.core.hand.reachability import ReachabilityManifold
from fingertip_grasp_ros.core.stopping import CHECK_EVERY, StopCheck
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

#: Psi paid per metre of approach-constraint violation, at least (1/m): with the clearance
#: weight 0 a hand outside the arm's reach must still cost more than any quality is worth.
OUTSIDE_WEIGHT = 100.0
#: With an approach constraint, each hypothesis weighs this many times more reachability
#: samples: the few nearest may all come from outside the cone.
APPROACH_CANDIDATES = 4


@dataclass(frozen=True)
class SearchConfig:
    """Tunables of Algorithm 1.

    Attributes
    ----------
    max_iterations : int
        Refinement steps per level (paper: 100). Range [1, 100000].
    temperature : float
        T of Eq. 6, in units of Psi. Range (0, 10].
    reachability_weight : float
        -beta of Eq. 1 (paper: 0.4). Range [0, 100].
    friction : float
        Coulomb coefficient mu. Range [0, 5].
    cone_edges : int
        Edges of each linearised friction cone. Range [3, 64].
    max_extension_candidates : int
        Children combinations tried at an extension step (a random subset when there are
        more). Range [1, 100000].
    search_cone_edges : int
        Cone edges while searching. Four edges span a pyramid inside the eight-edge one, so a
        hypothesis that is force closure with 4 is so with 8; the search is cheaper and the
        planner reports Q with ``cone_edges``. Range [3, 64].
    clearance_weight : float
        gamma, per metre of palm intrusion (see the module docstring). Range [0, 10000] 1/m.
    clearance_candidates : int
        Nearest reachability samples considered per hypothesis. Range [1, 1000].
    normal_weight : float
        Metres of pad-centre error weighing like one unit of normal error when aligning a
        sample's pads to contacts. Range [0, 1] m.
    """

    max_iterations: int = tunable(100, 1, 100000,
                                  doc='Algorithm 1 refinement steps per level (paper: 100)')
    temperature: float = tunable(0.01, 0, 10, low_open=True,
                                 doc='T of the acceptance probability, Eq. 6')
    reachability_weight: float = tunable(0.4, 0, 100, doc='-beta of Psi = Q + beta R (paper: 0.4)')
    friction: float = tunable(0.5, 0, 5, doc='Coulomb friction coefficient mu')
    cone_edges: int = tunable(8, 3, 64,
                              doc='edges of each linearised friction cone for the reported Q')
    max_extension_candidates: int = tunable(512, 1, 100000,
                                            doc='children combinations tried per extension step')
    search_cone_edges: int = tunable(4, 3, 64,
                                     doc='cone edges while searching (4 is a conservative, '
                                         'faster bound)')
    clearance_weight: float = tunable(100.0, 0, 10000, unit='1/m',
                                      doc='gamma: Psi penalty per metre of palm intrusion (0: '
                                          "the paper's Psi)")
    clearance_candidates: int = tunable(4, 1, 1000,
                                        doc='nearest reachability samples considered per '
                                            'hypothesis')
    normal_weight: float = tunable(0.02, 0, 1, unit='m',
                                   doc='metres of pad error that weigh like one unit of normal '
                                       'error')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class Evaluation:
    """Psi of one hypothesis: Q (with the search's cone edges), R, the palm intrusion D
    (metres), how far (m) the palm region of the chosen sample's hand reaches below the support
    plane's margin (0 without a plane), the chosen reachability sample, and how far (m) its
    hand is outside the approach constraint
    (:meth:`~fingertip_grasp_ros.core.hand.approach.ApproachConstraint.violation`)."""

    psi: float
    quality: float
    residual: float
    sample: int
    intrusion: float = 0.0
    below_support: float = 0.0
    outside_approach: float = 0.0


class GraspObjective:
    """Psi over hypotheses of a hierarchy, memoised per (level, cells).

    Parameters
    ----------
    hierarchy : FingertipHierarchy
    manifold : ReachabilityManifold
    config : SearchConfig
    obstacle_points : array-like, shape (n, 3), optional
        Object points for the palm clearance, object frame; the fingertip units by default.
    support : SupportPlane, optional
        The table: a sample whose palm region, or a distal link (closed on the contacts or
        pre-shaped, :mod:`~fingertip_grasp_ros.core.hand.finger_corners`), would reach below
        ``support_margin`` above it costs as a palm intrusion of that depth (so the search
        prefers hands from above), and the planner refuses a hypothesis that still needs one
        before realising it.
    support_margin : float
        Metres the hand keeps above the support plane.
    preshape_opening : float, optional
        Radians the fingers open to pre-shape (the realisation's): with a support, the distal
        links are checked pre-shaped too. None: the palm region only.
    stop : StopCheck, optional
        Checked every :data:`~fingertip_grasp_ros.core.stopping.CHECK_EVERY` evaluations, so
        a search stops within a few milliseconds of its plan's deadline or cancel.
    approach : ApproachConstraint, optional
        Where the hand may come from: a sample whose aligned hand is outside costs as a palm
        intrusion of its violation (at least :data:`OUTSIDE_WEIGHT` per metre), so the search
        goes where the arm can reach, and the planner refuses a hypothesis still outside.
    """

    def __init__(self, hierarchy: FingertipHierarchy, manifold: ReachabilityManifold,
                 config: SearchConfig = SearchConfig(), obstacle_points=None, support=None,
                 support_margin: float = 0.0, stop: StopCheck | None = None,
                 approach: ApproachConstraint | None = None,
                 preshape_opening: float | None = None):
        self.stop = stop
        self.approach = approach if approach is not None and approach.active else None
        self.hierarchy = hierarchy
        self.manifold = manifold
        self.config = config
        self.support, self.support_margin = support, float(support_margin)
        self._corners = (None if support is None or preshape_opening is None else
                         finger_corners(manifold, preshape_opening))
        self.obstacle_points = np.asarray(
            hierarchy.space.positions if obstacle_points is None else obstacle_points, float)
        self.torque_scale = max(hierarchy.space.object_radius, 1e-3)
        self.evaluations = 0
        self._memo = {}

    def contacts(self, level: int, cells) -> tuple[np.ndarray, np.ndarray]:
        """Representative positions and outward normals, (3, 3) each."""
        layer = self.hierarchy.levels[level]
        cells = np.asarray(cells)
        return layer.positions[cells], layer.normals[cells]

    def __call__(self, level: int, cells, parts=None) -> Evaluation:
        """Psi of the hypothesis ``cells`` at ``level``; ``parts`` from :meth:`psi_bounds` for
        the same hypothesis saves computing them again."""
        key = (level, tuple(int(c) for c in cells))
        if key not in self._memo:
            self.evaluations += 1
            if self.stop is not None and self.evaluations % CHECK_EVERY == 0:
                self.stop.check()
            wrenches, cost = parts or self._parts(*key)
            quality = quality_of_wrenches(wrenches)
            residual, sample, intrusion, below, outside, total = cost
            self._memo[key] = Evaluation(quality - total, quality, residual, sample,
                                         intrusion, below, outside)
        return self._memo[key]

    def psi_bounds(self, level: int, hypotheses) -> list:
        """Upper bounds of Psi of many hypotheses (rows of cells) without their hulls, in one
        array pass: per hypothesis, the bound and the parts to pass to :meth:`__call__` (None
        when Psi is known, which is then the bound). The reachability and clearance terms are
        exact, Q is bounded by :func:`~fingertip_grasp_ros.core.grasp.quality.quality_upper_bound`.
        An extension evaluates its combinations best bound first and stops at the first bound
        its best Psi reaches, sparing most of them the qhull."""
        hypotheses = [tuple(int(c) for c in cells) for cells in hypotheses]
        known = [(level, cells) in self._memo for cells in hypotheses]
        fresh = [cells for cells, seen in zip(hypotheses, known) if not seen]
        if self.stop is not None:
            self.stop.check()
        parts = iter(self._parts_many(level, fresh) if fresh else [])
        bounds = []
        for cells, seen in zip(hypotheses, known):
            if seen:
                bounds.append((self._memo[(level, cells)].psi, None))
            else:
                part = next(parts)
                bounds.append((quality_upper_bound(part[0]) - part[1][-1], part))
        return bounds

    def _parts(self, level: int, cells: tuple):
        """The search wrenches of a hypothesis and its cost (see :meth:`_parts_many`)."""
        return self._parts_many(level, [cells])[0]

    def _parts_many(self, level: int, hypotheses) -> list:
        """For each hypothesis (cells, one row each), its search wrenches, shape (3 *
        search_cone_edges, 6), and its cost: (residual, sample, intrusion, below, outside,
        cost) of the
        best of its nearest reachability samples. One array pass for all of them: an
        extension weighs hundreds at once."""
        positions, normals = self.contacts(level, hypotheses)               # (m, 3, 3) each
        count, config = len(positions), self.config
        wrenches = contact_wrenches(
            positions.reshape(-1, 3), -normals.reshape(-1, 3), self.hierarchy.space.centroid,
            config.friction, self.torque_scale, config.search_cone_edges).reshape(count, -1, 6)
        candidates = config.clearance_candidates * (
            1 if self.approach is None else APPROACH_CANDIDATES)
        residuals, samples = self.manifold.nearest(positions, normals, candidates)  # (m, k)
        intrusion = below = outside = np.zeros(residuals.shape)
        if config.clearance_weight > 0 or self.support is not None or self.approach is not None:
            candidates = samples.shape[1]
            rotations, translations = align_pads(
                np.repeat(positions, candidates, axis=0), np.repeat(normals, candidates, axis=0),
                self.manifold.contact_positions[samples.reshape(-1)],
                self.manifold.contact_normals[samples.reshape(-1)], config.normal_weight)
            if config.clearance_weight > 0:
                intrusion = palm_intrusion(self.obstacle_points, rotations,
                                           translations).reshape(count, -1)
            if self.support is not None:
                height = palm_height(self.support.normal, self.support.offset, rotations,
                                     translations)
                if self._corners is not None:
                    corners = self._corners[self.manifold.configurations[samples.reshape(-1)]]
                    height = np.minimum(height, lowest_corner_height(
                        corners, self.support.normal, self.support.offset, rotations,
                        translations))
                below = np.maximum(self.support_margin - height, 0.0).reshape(count, -1)
            if self.approach is not None:
                outside = self.approach.violation(rotations, translations,
                                                  self.torque_scale).reshape(count, -1)
        cost = (config.reachability_weight * residuals
                + config.clearance_weight * (intrusion + below)
                + max(config.clearance_weight, OUTSIDE_WEIGHT) * outside)
        best = np.argmin(cost, axis=1)
        rows = np.arange(count)
        return [(wrenches[k], (float(residuals[k, b]), int(samples[k, b]),
                               float(intrusion[k, b]), float(below[k, b]),
                               float(outside[k, b]), float(cost[k, b])))
                for k, b in zip(rows, best)]


@dataclass
class SearchResult:
    """The outcome of one run of Algorithm 1.

    Attributes
    ----------
    cells : tuple of int
        The level-0 units of fingers 1, 2, 3 of the best hypothesis seen at level 0.
    evaluation : Evaluation
    trace : list of (level, psi, quality, residual)
        The current hypothesis after every refinement step, coarse to fine.
    evaluations : int
        Distinct objective evaluations made.
    """

    cells: tuple
    evaluation: Evaluation
    trace: list = field(default_factory=list)
    evaluations: int = 0


def improves(candidate: Evaluation, best: Evaluation | None) -> bool:
    """Whether ``candidate`` should replace the ``best`` hypothesis kept so far: a force-closure
    hypothesis (Q > 0) beats any that is not, then the higher Psi wins. A high Psi can come
    from a small R with Q <= 0; such a hypothesis is still returned when the run visited no
    force-closure one (the planner realises it all the same, see ``GraspPlanner.plan``)."""
    if best is None:
        return True
    return (candidate.quality > 0, candidate.psi) > (best.quality > 0, best.psi)


def accept_move(current: float, candidate: float, temperature: float, rng) -> bool:
    """Eq. 6: take a move from Psi ``current`` to ``candidate`` with probability
    1 / (1 + exp((current - candidate) / T))."""
    exponent = np.clip((current - candidate) / temperature, -700, 700)
    return 1.0 / (1.0 + np.exp(exponent)) >= rng.random()


def multilevel_search(objective: GraspObjective, rng: np.random.Generator | None = None,
                      exclude=frozenset()) -> SearchResult:
    """Run Algorithm 1 once over ``objective.hierarchy``.

    The result is the best level-0 hypothesis (see :func:`improves`) the run visited that is
    not in ``exclude`` (cells tuples: the planner passes those already realised and failed, so
    a restart that climbs back to one of them still returns something new); the last one
    visited when every visited hypothesis is excluded.

    Raises
    ------
    ValueError
        When the space has fewer than 3 units (three fingers need three distinct units).
    """
    rng = np.random.default_rng() if rng is None else rng
    hierarchy, config = objective.hierarchy, objective.config
    if len(hierarchy.space) < 3:
        raise ValueError(f'a 3-finger grasp needs at least 3 fingertip units, '
                         f'the space has {len(hierarchy.space)}')
    top = hierarchy.search_top_level
    while top > 0 and len(hierarchy.levels[top]) < 3:
        top -= 1
    trace, best = [], None
    current = tuple(int(c) for c in rng.choice(len(hierarchy.levels[top]), 3, replace=False))
    for level in range(top, -1, -1):
        layer = hierarchy.levels[level]
        if level < top:
            current = _extend(objective, level, current, rng)
        value = objective(level, current)
        for _ in range(config.max_iterations):
            finger = int(rng.integers(3))
            neighbours = layer.neighbours_of(current[finger])
            if len(neighbours):
                move = int(neighbours[rng.integers(len(neighbours))])
                if move not in current:
                    candidate = current[:finger] + (move,) + current[finger + 1:]
                    candidate_value = objective(level, candidate)
                    if accept_move(value.psi, candidate_value.psi, config.temperature, rng):
                        current, value = candidate, candidate_value
            trace.append((level, value.psi, value.quality, value.residual))
            if (level == 0 and current not in exclude
                    and improves(value, None if best is None else best[1])):
                best = (current, value)
        if level == 0 and best is None:
            best = (current, value)
    return SearchResult(best[0], best[1], trace, objective.evaluations)


def _extend(objective: GraspObjective, level: int, coarse: tuple, rng) -> tuple:
    """The best distinct combination of the children (at ``level``) of the coarse cells."""
    parent_layer = objective.hierarchy.levels[level + 1]
    children = [parent_layer.children_of(c) for c in coarse]
    total = int(np.prod([len(c) for c in children]))
    limit = objective.config.max_extension_candidates
    if total <= limit:
        combos = itertools.product(*children)
    else:
        combos = (tuple(int(c[rng.integers(len(c))]) for c in children) for _ in range(limit))
    # Best bound first: once the best Psi found reaches the next bound, no remaining
    # combination can beat it. Ties go to the earlier combination, as in a plain scan.
    distinct = [(order, combo) for order, combo in
                enumerate(tuple(int(c) for c in combo) for combo in combos)
                if len(set(combo)) == 3]
    bounds = objective.psi_bounds(level, [combo for _, combo in distinct])
    bounded = [(*bound, order, combo) for bound, (order, combo) in zip(bounds, distinct)]
    bounded.sort(key=lambda entry: (-entry[0], entry[2]))
    best, best_value, best_order = None, None, None
    for bound, parts, order, combo in bounded:
        if best_value is not None and bound + DEGENERATE_TOLERANCE < best_value.psi:
            break
        value = objective(level, combo, parts)
        if (best_value is None or value.psi > best_value.psi
                or (value.psi == best_value.psi and order < best_order)):
            best, best_value, best_order = combo, value, order
    if best is None:  # every combination shared a cell: take distinct children at random
        best = tuple(int(c[rng.integers(len(c))]) for c in children)
    return best
