"""The export to DexGraspBench's layout: what its evaluator loads, from a dataset's files."""
import json

import numpy as np
import pytest

from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.dexgraspbench_export import hand_qpos, squeeze_joints


def test_a_dataset_exports_to_dexgraspbenchs_files(tmp_path, capsys, manifold):
    mujoco = pytest.importorskip('mujoco', reason='mujoco is not installed: the exported '
                                 'hand MJCF is not checked')
    dataset = tmp_path / 'dataset'
    assert main(['dataset', '--objects', 'milk_box', '--grasps', '2', '--out', str(dataset),
                 '--max-rounds', '10', '--judges', 'stable']) == 0
    out = tmp_path / 'dexgraspbench'
    assert main(['export-dexgraspbench', str(dataset), '--out', str(out)]) == 0
    assert 'grasps in' in capsys.readouterr().out
    files = sorted((out / 'grasp_barrett' / 'graspdata' / 'milk_box' / 'scale100_pose000')
                   .glob('*.npy'))
    assert files
    record = np.load(files[0], allow_pickle=True).item()
    assert set(record) >= {'obj_path', 'obj_scale', 'obj_pose', 'pregrasp_qpos', 'grasp_qpos',
                           'squeeze_qpos'}
    assert record['obj_pose'].tolist() == [0, 0, 0, 1, 0, 0, 0] and record['obj_scale'] == 1
    for key in ('pregrasp_qpos', 'grasp_qpos', 'squeeze_qpos'):
        assert record[key].shape == (15,)
        assert np.linalg.norm(record[key][3:7]) == pytest.approx(1.0)
    # the squeeze closes past the grasp, the pre-grasp is open of it
    assert np.all(record['squeeze_qpos'][7:] >= record['grasp_qpos'][7:])
    assert np.all(record['pregrasp_qpos'][7:] <= record['grasp_qpos'][7:] + 1e-12)
    # the object folder as DexGraspBench's BaseEval and MjHO read it
    info = json.loads((tmp_path / record['obj_path'] / 'info' / 'simplified.json').read_text())
    assert info['mass'] == pytest.approx(400 * 0.07 * 0.07 * 0.2, rel=0.01)
    assert info['mass'] / (info['density'] * info['scale'] ** 3) > 0
    pieces = list((tmp_path / record['obj_path'] / 'urdf' / 'meshes').glob('convex_piece_*.obj'))
    assert pieces
    # the hand compiles in MuJoCo, with the joints in the qpos order
    model = mujoco.MjModel.from_xml_path(str(out / 'hand' / 'barrett.xml'))
    assert model.njnt == 8 and model.nu == 8
    assert 'mocap: True' in (out / 'hand' / 'barrett.yaml').read_text()


def test_qpos_layout_and_squeeze():
    qpos = hand_qpos([1.0, 2.0, 3.0], [0.0, 0.0, 1.0, 0.0], np.arange(8) * 0.1)
    assert qpos[:7].tolist() == [1, 2, 3, 0, 0, 0, 1]  # w first
    squeezed = squeeze_joints(np.array([0.5, 2.4, 0.8, 0.5, 1.0, 0.3, 1.0, 0.3]), 0.1)
    assert squeezed[[0, 3]].tolist() == [0.5, 0.5]  # the spread holds
    assert squeezed[1] == pytest.approx(2.44) and squeezed[2] == pytest.approx(0.84)  # limits
    assert squeezed[4] == pytest.approx(1.1)


def test_export_refuses_a_folder_without_a_dataset(tmp_path, capsys):
    assert main(['export-dexgraspbench', str(tmp_path), '--out', str(tmp_path / 'o')]) == 2
    assert 'no .parquet files' in capsys.readouterr().err
