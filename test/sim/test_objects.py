import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.sim.objects import BUILTIN_OBJECTS, load_object


@pytest.mark.parametrize('name', sorted(BUILTIN_OBJECTS) + ['random_0', 'random_999'])
def test_every_builtin_object_is_hand_sized_and_centred(name):
    mesh = load_object(name)
    assert 0.02 < mesh.extent.max() < 0.25, mesh.extent
    centre = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    assert_allclose(centre, 0, atol=1e-9)


def test_bunny_is_fifteen_centimetres_tall_with_ears_up():
    mesh = load_object('bunny')
    assert mesh.extent[2] == pytest.approx(0.15)
    # The ears are the narrow top: the top fifth is much narrower than the bottom fifth.
    z = mesh.vertices[:, 2]
    top = mesh.vertices[z > 0.045]
    bottom = mesh.vertices[z < -0.045]
    assert np.ptp(top[:, 1]) < np.ptp(bottom[:, 1])


def test_milk_box_and_mug_sizes():
    assert_allclose(load_object('milk_box').extent, [0.07, 0.07, 0.20])
    mug = load_object('mug')
    assert 0.09 < mug.extent[2] < 0.11 and 0.07 < mug.extent[0] < 0.09


def test_unknown_objects_are_named_in_the_error():
    with pytest.raises(ValueError, match="unknown object 'spoonx'.*bunny"):
        load_object('spoonx')
    with pytest.raises(ValueError, match='1000'):
        load_object('random_1000')


def _facet_angles_deg(mesh):
    """Angles between the normals of triangles sharing an edge (winding ignored: pybullet's
    bunny mixes both)."""
    _, normals = mesh.triangle_areas_and_normals()
    edges = np.sort(mesh.triangles[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    owner = np.repeat(np.arange(len(mesh.triangles)), 3)
    _, edge_id = np.unique(edges, axis=0, return_inverse=True)
    order = np.argsort(edge_id.ravel(), kind='stable')
    ids, owners = edge_id.ravel()[order], owner[order]
    pairs = ids[1:] == ids[:-1]
    a, b = owners[:-1][pairs], owners[1:][pairs]
    cosine = np.abs(np.sum(normals[a] * normals[b], axis=1))
    return np.degrees(np.arccos(np.clip(cosine, 0, 1)))


@pytest.mark.parametrize('name', ['bunny', 'mug'])
def test_bunny_and_mug_are_smoothed_so_a_pad_does_not_sit_across_a_crease(name, monkeypatch):
    smooth = load_object(name)
    monkeypatch.setitem(BUILTIN_OBJECTS, name,
                        dataclasses.replace(BUILTIN_OBJECTS[name], smoothing=0))
    raw = load_object(name)
    assert len(smooth.triangles) == 16 * len(raw.triangles)  # two rounds of Loop subdivision
    assert np.percentile(_facet_angles_deg(smooth), 90) < 0.5 * np.percentile(
        _facet_angles_deg(raw), 90)
    assert_allclose(smooth.extent, raw.extent, rtol=0.06)  # the shape stays the shape
