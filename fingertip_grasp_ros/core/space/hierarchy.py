"""The fingertip-space hierarchy (paper Sec. III-B): agglomerative clustering and its DAG.

Distance (Eq. 4). The paper writes d = ||(p_i - p_j) + alpha (n_i - n_j)||. Read literally (one
3-vector) the two terms can cancel: on a concave bowl of radius alpha, p + alpha n is the same
point for every unit, so the whole inside would look like one place. We use the reading that
keeps both terms apart, d^2 = ||p_i - p_j||^2 + (alpha s)^2 ||n_i - n_j||^2, i.e. Euclidean
distance between the features (p, alpha s n). ``alpha`` is relative to the object's size
``s`` (the largest centroid-to-point distance), so alpha = 1 (the paper's value) weighs
normals turned 60 degrees apart (||dn|| = 1) like units one object radius apart, whatever the
object's scale. Clustering is Ward linkage (scipy) on these features.

Levels. Level 0 is the fingertip space itself (|Phi| = z_0 cells of one unit each). Levels
1 … l-1 have z_i cells in a geometric progression from z_0 down to ``top_cells`` at level
l-1; level l is the single root. All levels are cuts of one dendrogram, so each finer cell lies
in exactly one coarser cell. A cell's representative is the median position and the mean
(normalised) normal of its units.

Graph G_Phi. Parent/child edges between a cell and the cells it contains; neighbour edges
between siblings (same parent) and cousins (parents that are siblings), i.e. between cells of
one level that share a grandparent (a parent, just below the root). Children and neighbours
are stored in CSR arrays, so looking either up is constant time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import linkage

from fingertip_grasp_ros.core.space.fingertip_space import FingertipSpace
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


@dataclass(frozen=True)
class HierarchyConfig:
    """Tunables of the hierarchy.

    Attributes
    ----------
    levels : int
        l, the number of levels below the root (paper: 4). Range [1, 8].
    top_cells : int
        Cells at level l-1, where the search starts (paper: 20). Range [2, 1000].
    alpha : float
        Weight of normals against positions in Eq. 4, in units of the object's size (paper:
        1). Range [0, 10].
    """

    levels: int = tunable(4, 1, 8, doc='hierarchy levels below the root (paper: 4)')
    top_cells: int = tunable(20, 2, 1000, doc='cells at the coarsest searched level (paper: 20)')
    alpha: float = tunable(1.0, 0, 10, unit='object sizes',
                           doc='weight of normals against positions in the clustering, in object'
                               ' sizes')

    def __post_init__(self):
        validate_tunables(self)


def _csr(groups: np.ndarray, count: int):
    """Indptr (count + 1,) and members of each group id 0 … count-1, members ascending."""
    order = np.argsort(groups, kind='stable')
    indptr = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(np.bincount(groups, minlength=count), out=indptr[1:])
    return indptr, order.astype(np.int64)


@dataclass(frozen=True, eq=False)
class HierarchyLevel:
    """One level of the hierarchy.

    Attributes
    ----------
    positions : ndarray, shape (z, 3)
        Cell representatives' positions (median of the units').
    normals : ndarray, shape (z, 3)
        Cell representatives' unit normals (normalised mean of the units').
    parent : ndarray, shape (z,)
        Index of each cell's parent in the next coarser level; -1 at the root.
    unit_indptr, unit_indices : ndarray
        CSR: the fingertip units (level-0 indices) in each cell.
    child_indptr, child_indices : ndarray
        CSR: the cells of the next finer level inside each cell (empty at level 0).
    neighbour_indptr, neighbour_indices : ndarray
        CSR: siblings and cousins of each cell, itself excluded.
    """

    positions: np.ndarray
    normals: np.ndarray
    parent: np.ndarray
    unit_indptr: np.ndarray
    unit_indices: np.ndarray
    child_indptr: np.ndarray
    child_indices: np.ndarray
    neighbour_indptr: np.ndarray
    neighbour_indices: np.ndarray

    def __len__(self) -> int:
        return self.positions.shape[0]

    def units_of(self, cell: int) -> np.ndarray:
        return self.unit_indices[self.unit_indptr[cell]:self.unit_indptr[cell + 1]]

    def children_of(self, cell: int) -> np.ndarray:
        return self.child_indices[self.child_indptr[cell]:self.child_indptr[cell + 1]]

    def neighbours_of(self, cell: int) -> np.ndarray:
        return self.neighbour_indices[self.neighbour_indptr[cell]:self.neighbour_indptr[cell + 1]]


@dataclass(frozen=True, eq=False)
class FingertipHierarchy:
    """The hierarchy over one fingertip space.

    Attributes
    ----------
    space : FingertipSpace
    levels : list of HierarchyLevel
        ``levels[0]`` is the fingertip space, ``levels[-1]`` the root (one cell).
    labels : ndarray, shape (len(levels), M)
        ``labels[i, u]`` is the level-i cell of unit u.
    """

    space: FingertipSpace
    levels: list
    labels: np.ndarray

    @property
    def search_top_level(self) -> int:
        """The coarsest level below the root: where Algorithm 1 starts (paper: l - 1)."""
        return len(self.levels) - 2

    @property
    def cell_counts(self) -> list[int]:
        return [len(level) for level in self.levels]


def level_sizes(unit_count: int, config: HierarchyConfig) -> list[int]:
    """z_0 > z_1 > … > z_l = 1: geometric from ``unit_count`` to ``top_cells`` at level l-1,
    then the root; repeated sizes (a small space) are merged, so sizes strictly decrease."""
    if unit_count < 1:
        raise ValueError('a hierarchy needs at least one fingertip unit')
    top = min(config.top_cells, unit_count)
    steps = config.levels - 1
    if steps == 0:
        sizes = [unit_count]
    else:
        ratio = (top / unit_count) ** (1.0 / steps)
        sizes = [int(round(unit_count * ratio ** i)) for i in range(steps)] + [top]
    sizes = sizes + [1]
    strictly = [sizes[0]]
    for size in sizes[1:]:
        if size < strictly[-1]:
            strictly.append(size)
    return strictly


def _cut_labels(merges: np.ndarray, unit_count: int, clusters: int) -> np.ndarray:
    """Cluster labels (M,) after the first ``unit_count - clusters`` merges of ``merges``
    (a scipy linkage matrix), numbered 0 … clusters-1 in order of first appearance."""
    node_count = 2 * unit_count - 1
    parent = np.full(node_count, -1, dtype=np.int64)
    parent[merges[:, 0].astype(np.int64)] = np.arange(unit_count, node_count)
    parent[merges[:, 1].astype(np.int64)] = np.arange(unit_count, node_count)
    formed = unit_count + (unit_count - clusters)  # node ids below this exist at the cut
    cluster = np.full(node_count, -1, dtype=np.int64)
    next_label = 0
    for node in range(formed - 1, -1, -1):  # top-down: parents before children
        up = parent[node]
        if up == -1 or up >= formed:
            cluster[node] = next_label
            next_label += 1
        else:
            cluster[node] = cluster[up]
    _, labels = np.unique(cluster[:unit_count], return_inverse=True)
    return labels.reshape(-1).astype(np.int64)


def build_hierarchy(space: FingertipSpace, config: HierarchyConfig = HierarchyConfig()
                    ) -> FingertipHierarchy:
    """Cluster ``space`` into levels and build G_Phi (see the module docstring).

    Raises
    ------
    ValueError
        When the space has no units.
    """
    unit_count = len(space)
    sizes = level_sizes(unit_count, config)
    if unit_count > 1:
        features = np.hstack([space.positions,
                              config.alpha * space.object_radius * space.normals])
        merges = linkage(features, method='ward')
        labels = np.stack([_cut_labels(merges, unit_count, size) for size in sizes])
    else:
        labels = np.zeros((len(sizes), 1), dtype=np.int64)
    labels[0] = np.arange(unit_count)  # level 0: one unit per cell, in the space's order

    levels = []
    for i, size in enumerate(sizes):
        unit_indptr, unit_indices = _csr(labels[i], size)
        if i == 0:
            positions, normals = space.positions, space.normals
        else:
            positions = np.empty((size, 3))
            normal_sum = np.zeros((size, 3))
            np.add.at(normal_sum, labels[i], space.normals)
            for cell in range(size):
                positions[cell] = np.median(
                    space.positions[unit_indices[unit_indptr[cell]:unit_indptr[cell + 1]]], axis=0)
            length = np.linalg.norm(normal_sum, axis=1)
            normals = normal_sum / np.maximum(length, 1e-12)[:, None]
            # Normals that cancel (a cell around a thin rim): use the first unit's normal.
            flat = length < 1e-9
            normals[flat] = space.normals[unit_indices[unit_indptr[:-1][flat]]]
        first_unit = unit_indices[unit_indptr[:-1]]
        parent = labels[i + 1][first_unit] if i + 1 < len(sizes) else np.full(size, -1)
        if i > 0:
            child_parent = levels[i - 1].parent
            child_indptr, child_indices = _csr(child_parent, size)
        else:
            child_indptr, child_indices = np.zeros(size + 1, dtype=np.int64), np.zeros(0, np.int64)
        # Neighbours share a grandparent (siblings and cousins); below the root, a parent.
        if i + 2 < len(sizes):
            group = labels[i + 2][first_unit]
        elif i + 1 < len(sizes):
            group = parent
        else:
            group = np.zeros(size, dtype=np.int64)
        neighbour_indptr, neighbour_indices = _neighbours(group)
        levels.append(HierarchyLevel(np.ascontiguousarray(positions), normals,
                                     parent.astype(np.int64), unit_indptr, unit_indices,
                                     child_indptr, child_indices,
                                     neighbour_indptr, neighbour_indices))
    return FingertipHierarchy(space, levels, labels)


def _neighbours(group: np.ndarray):
    """CSR of, for each cell, the other cells with the same ``group`` id."""
    size = group.size
    group_indptr, members = _csr(group, int(group.max()) + 1)
    degree = np.diff(group_indptr)[group] - 1
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(degree, out=indptr[1:])
    indices = np.empty(indptr[-1], dtype=np.int64)
    for cell in range(size):
        g = group[cell]
        same = members[group_indptr[g]:group_indptr[g + 1]]
        indices[indptr[cell]:indptr[cell + 1]] = same[same != cell]
    return indptr, indices
