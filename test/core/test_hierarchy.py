import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from fingertip_grasp_ros.core.space.fingertip_space import FingertipSpace
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig, build_hierarchy, level_sizes


def random_space(rng, count=600):
    """Units spread over a sphere of 8 cm: a curved object's fingertip space."""
    normals = rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return FingertipSpace(0.08 * normals, normals, 0.0115, count, np.zeros(3), 0.08, 'object')


@pytest.fixture
def hierarchy(rng):
    return build_hierarchy(random_space(rng))


def test_level_sizes_are_geometric_from_units_to_twenty_then_root():
    sizes = level_sizes(2000, HierarchyConfig())
    assert sizes[0] == 2000 and sizes[3] == 20 and sizes[-1] == 1 and len(sizes) == 5
    ratios = np.array(sizes[:4][:-1]) / np.array(sizes[1:4])
    assert_allclose(ratios, ratios[0], rtol=0.05)
    assert level_sizes(12, HierarchyConfig()) == [12, 1]
    assert level_sizes(1, HierarchyConfig()) == [1]


def test_every_level_partitions_the_units_and_nests(hierarchy):
    units = len(hierarchy.space)
    assert hierarchy.cell_counts == level_sizes(units, HierarchyConfig())
    for i, level in enumerate(hierarchy.levels):
        members = np.sort(level.unit_indices)
        assert_array_equal(members, np.arange(units))  # each unit in exactly one cell
        for cell in range(len(level)):
            assert_array_equal(hierarchy.labels[i, level.units_of(cell)], cell)
        if i + 1 < len(hierarchy.levels):
            # Each finer cell lies in exactly one coarser cell: all its units share a parent.
            for cell in range(len(level)):
                parents = np.unique(hierarchy.labels[i + 1, level.units_of(cell)])
                assert_array_equal(parents, [level.parent[cell]])
    assert hierarchy.levels[-1].parent.tolist() == [-1]


def test_children_are_the_cells_whose_parent_is_the_cell(hierarchy):
    for i in range(1, len(hierarchy.levels)):
        level, finer = hierarchy.levels[i], hierarchy.levels[i - 1]
        for cell in range(len(level)):
            children = level.children_of(cell)
            assert len(children) > 0
            assert np.all(finer.parent[children] == cell)
        assert sum(len(level.children_of(c)) for c in range(len(level))) == len(finer)


def test_neighbours_are_symmetric_siblings_and_cousins(hierarchy):
    for i, level in enumerate(hierarchy.levels[:-1]):
        pairs = {(c, int(n)) for c in range(len(level)) for n in level.neighbours_of(c)}
        assert all((b, a) in pairs for a, b in pairs)
        assert all(a != b for a, b in pairs)
        for cell in range(len(level)):
            parent = level.parent[cell]
            siblings = set(np.flatnonzero(level.parent == parent).tolist()) - {cell}
            assert siblings <= set(level.neighbours_of(cell).tolist())
            if i + 2 < len(hierarchy.levels):
                upper = hierarchy.levels[i + 1]
                aunts = np.flatnonzero(upper.parent == upper.parent[parent])
                cousins = set(np.flatnonzero(np.isin(level.parent, aunts)).tolist()) - {cell}
                assert set(level.neighbours_of(cell).tolist()) == cousins


def test_representatives_are_median_position_and_mean_normal(hierarchy):
    space = hierarchy.space
    level = hierarchy.levels[2]
    for cell in range(len(level)):
        units = level.units_of(cell)
        assert_allclose(level.positions[cell], np.median(space.positions[units], axis=0))
        mean = space.normals[units].mean(axis=0)
        assert_allclose(level.normals[cell], mean / np.linalg.norm(mean), atol=1e-12)
    assert_allclose(hierarchy.levels[0].positions, space.positions)


def test_same_input_same_hierarchy(rng):
    space = random_space(rng)
    first, second = build_hierarchy(space), build_hierarchy(space)
    assert_array_equal(first.labels, second.labels)


def test_alpha_trades_normals_against_positions(rng):
    """Positions and normals drawn independently: alpha = 0 clusters by position only
    (compact cells), a large alpha by normal only (cells of parallel normals)."""
    normals = rng.normal(size=(500, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    positions = rng.uniform(-0.05, 0.05, (500, 3))
    space = FingertipSpace(positions, normals, 0.0115, 500, np.zeros(3), 0.08, 'object')

    def spreads(alpha):
        h = build_hierarchy(space, HierarchyConfig(alpha=alpha))
        level = h.levels[h.search_top_level]
        position, agreement = [], []
        for cell in range(len(level)):
            units = level.units_of(cell)
            position.append(np.linalg.norm(positions[units] - positions[units].mean(0), axis=1)
                            .mean())
            agreement.append(np.mean(normals[units] @ level.normals[cell]))
        return np.mean(position), np.mean(agreement)

    compact, loose_normals = spreads(0.0)
    spread_out, parallel = spreads(10.0)
    assert compact < 0.7 * spread_out
    assert parallel > loose_normals + 0.3


def test_flat_patch_and_its_back_face_split_by_normals(rng):
    """Two parallel faces 2 mm apart with opposite normals: alpha keeps them in separate top
    cells although their positions nearly coincide."""
    xy = rng.uniform(-0.05, 0.05, (400, 2))
    front = np.column_stack([xy, np.full(400, 0.001)])
    back = np.column_stack([xy, np.full(400, -0.001)])
    normals = np.vstack([np.tile([0, 0, 1.0], (400, 1)), np.tile([0, 0, -1.0], (400, 1))])
    space = FingertipSpace(np.vstack([front, back]), normals, 0.0115, 800, np.zeros(3), 0.07,
                           'object')
    h = build_hierarchy(space)
    top = h.labels[h.search_top_level]
    assert not set(top[:400]) & set(top[400:])


def test_config_is_validated():
    with pytest.raises(ValueError, match='levels'):
        HierarchyConfig(levels=0)
    with pytest.raises(ValueError, match='top_cells'):
        HierarchyConfig(top_cells=1)
