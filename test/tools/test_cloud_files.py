"""Cloud files from a camera: a PCD's VIEWPOINT is honoured, a point file without one is a
sensor frame with the sensor at the origin, a mesh is a complete scan; `plan --cloud` of a
saved tabletop frame plans as the same frame does through `--table`, and says which viewpoint
and up it used, or why completion was skipped."""
import json

import numpy as np
import open3d as o3d
import pytest
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.geometry.cloud import load_cloud
from fingertip_grasp_ros.core.geometry.mesh import make_box
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene
from fingertip_grasp_ros.tools.cli import main


def write_points(path, points):
    o3d.io.write_point_cloud(str(path), o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(np.asarray(points, dtype=float))), write_ascii=True)


@pytest.fixture(scope='module')
def mug_frame():
    return TabletopScene(load_object('mug')).view(rng=np.random.default_rng(0))


def test_a_pcd_viewpoint_is_honoured(tmp_path, rng):
    path = tmp_path / 'view.pcd'
    write_points(path, rng.random((200, 3)) + [0, 0, 1.0])
    text = path.read_text()
    assert 'VIEWPOINT 0 0 0 1 0 0 0' in text
    # the sensor at (0.1, 0.2, -0.3), turned 90 degrees about x: its optical axis is -y
    half = np.sqrt(0.5)
    path.write_text(text.replace('VIEWPOINT 0 0 0 1 0 0 0',
                                 f'VIEWPOINT 0.1 0.2 -0.3 {half} {half} 0 0'))
    cloud = load_cloud(path)
    assert_allclose(cloud.viewpoint, [0.1, 0.2, -0.3])
    assert_allclose(cloud.view_axis, [0, -1, 0], atol=1e-9)
    assert load_cloud(path, viewpoint=None).viewpoint is None
    assert_allclose(load_cloud(path, viewpoint=(1, 2, 3)).viewpoint, [1, 2, 3])
    path.write_text(text.replace('VIEWPOINT 0 0 0 1 0 0 0', 'VIEWPOINT 0 0 zero 1 0 0 0'))
    with pytest.raises(ValueError, match='VIEWPOINT'):
        load_cloud(path)


def test_point_files_are_sensor_frames_and_meshes_complete_scans(tmp_path, rng):
    ahead = tmp_path / 'ahead.ply'
    write_points(ahead, rng.random((200, 3)) + [0, 0, 0.5])
    assert_allclose(load_cloud(ahead).viewpoint, [0, 0, 0])
    around = tmp_path / 'around.xyz'
    write_points(around, rng.random((200, 3)) - 0.5)  # points all round the origin: merged
    assert load_cloud(around).viewpoint is None
    mesh = tmp_path / 'box.obj'
    box = make_box((0.05, 0.06, 0.1)).to_open3d()
    box.compute_vertex_normals()
    o3d.io.write_triangle_mesh(str(mesh), box)
    assert load_cloud(mesh, mesh_samples=500, rng=rng).viewpoint is None


def plan_json(tmp_path, name, arguments, capsys):
    out = tmp_path / f'{name}.json'
    code = main(['plan', *arguments, '--json', str(out), '--max-rounds', '20',
                 '--time-budget', '60'])
    text = capsys.readouterr().out
    return code, text, json.loads(out.read_text())


def test_a_ply_of_a_tabletop_frame_plans_as_the_frame_does_through_table(
        tmp_path, capsys, manifold, mug_frame):
    path = tmp_path / 'mug_frame.ply'
    write_points(path, mug_frame.optical_cloud().points)
    code_file, text_file, from_file = plan_json(tmp_path, 'file', ['--cloud', str(path)],
                                                capsys)
    code_table, _, from_table = plan_json(tmp_path, 'table', ['--object', 'mug', '--table'],
                                          capsys)
    assert 'view: viewpoint (0, 0, 0)' in text_file
    assert 'completion: completed by mirror' in text_file
    for code, record in ((code_file, from_file), (code_table, from_table)):
        assert code == 0 and record['success'], record['reason']
        assert record['completion'] == 'mirror' and record['scene']['objects'] == 1
    normals = [np.array(r['scene']['plane']['normal']) for r in (from_file, from_table)]
    assert np.degrees(np.arccos(np.clip(normals[0] @ normals[1], -1, 1))) < 2.0


def test_without_a_viewpoint_the_output_says_why_completion_was_skipped(
        tmp_path, capsys, manifold, mug_frame):
    path = tmp_path / 'mug_segmented.pcd'
    write_points(path, mug_frame.segmented_cloud().points)
    main(['plan', '--cloud', str(path), '--viewpoint', 'none', '--max-rounds', '1',
          '--time-budget', '20'])
    text = capsys.readouterr().out
    assert 'viewpoint none' in text and 'completion: no completion' in text
    assert '--viewpoint X,Y,Z' in text


@pytest.mark.parametrize('arguments', [['--up', '0,0'], ['--up', '0,0,0'],
                                       ['--viewpoint', '1,2']])
def test_bad_up_or_viewpoint_are_refused(arguments, capsys):
    with pytest.raises(SystemExit):
        main(['plan', *arguments])
    err = capsys.readouterr().err
    assert 'X,Y,Z' in err or 'zero' in err


def test_segmented_needs_a_table_frame(capsys):
    assert main(['plan', '--object', 'mug', '--segmented']) == 2
    assert '--table' in capsys.readouterr().err
