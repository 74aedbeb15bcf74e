"""Clutter on real frames of the virtual depth camera: a point on the second object gets a
grasp of the second object, judged on the true meshes; a point far from every object gets no
object, with the nearest one's distance; ``evaluate --clutter`` writes a record per object
asked for and resumes."""
import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.mesh import sample_surface
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.clutter import ClutterScene, clutter_layout
from fingertip_grasp_ros.sim.clutter_judge import ClutterJudge
from fingertip_grasp_ros.tools.clutter_evaluation import evaluate_clutter


@pytest.fixture(scope='module')
def clutter_frame():
    layout = clutter_layout(['mug', 'milk_box'], np.random.default_rng(5))
    return layout, ClutterScene(layout).view(rng=np.random.default_rng(1))


def in_table_frame(view, points):
    rotation, origin = view.camera_pose
    return np.asarray(points) @ rotation.T + origin


def test_a_point_on_the_second_object_gets_a_grasp_of_the_second_object(manifold,
                                                                        clutter_frame):
    """Over two seeds: every grasp's planned contacts lie nearer the second object's true
    mesh than the first's, executed among both objects its fingertips touch only the second
    and no link touches the first; at least one seed finds a grasp."""
    layout, view = clutter_frame
    surfaces = [cKDTree(sample_surface(o.mesh, 20000, np.random.default_rng(0))[0])
                for o in layout.objects]
    target = ObjectTarget(point=tuple(view.object_points(1).mean(axis=0)))
    found = []
    with ClutterJudge([o.mesh for o in layout.objects]) as judge:
        for seed in (0, 1):
            with GraspPlanner(PlannerConfig(max_rounds=30, time_budget=60),
                              manifold=manifold) as planner:
                result = planner.plan(view.cloud, seed=seed, target=target)
            assert len(result.scene.objects) == 2
            found.append(result.success or result.reason)
            for grasp in result.grasps:
                contacts = in_table_frame(view, grasp.contacts)
                on_second, on_first = (s.query(contacts)[0] for s in surfaces[::-1])
                assert np.all(on_second < on_first), (on_second, on_first)
                rotation, origin = view.camera_pose
                from scipy.spatial.transform import Rotation
                quat = (Rotation.from_matrix(rotation) * Rotation.from_quat(grasp.quat_xyzw)
                        ).as_quat()
                verdict = judge.judge(1, grasp.joint_positions, rotation @ grasp.position
                                      + origin, quat,
                                      preshape_positions=grasp.preshape_positions)
                assert verdict.fingertips_on_others == 0
                assert not verdict.wrong_object_touched and not verdict.neighbour_hit
    assert found.count(True) >= 1, found


def test_planned_hands_keep_off_the_true_meshes_of_neighbours_3_to_4_cm_away(manifold):
    """A prism with the milk box 3.1 cm and the bunny 3.6 cm from it, each asked for in turn:
    every grasp planned, executed among all three true meshes, keeps every link off the
    neighbours (none within 0.5 mm, none inside) at the pre-shape and closed, and its
    fingertips on the object asked for. The neighbours' far sides are not in the frame."""
    from scipy.spatial.transform import Rotation
    layout = clutter_layout(['prism', 'milk_box', 'bunny'], np.random.default_rng(4),
                            max_gap=0.04)
    view = ClutterScene(layout).view(rng=np.random.default_rng(1))
    rotation, origin = view.camera_pose
    judged = []
    with ClutterJudge([o.mesh for o in layout.objects]) as judge, \
            GraspPlanner(PlannerConfig(max_rounds=20, time_budget=120),
                         manifold=manifold) as planner:
        for index, placed in enumerate(layout.objects):
            target = ObjectTarget(point=tuple(view.object_points(index).mean(axis=0)))
            result = planner.plan(view.cloud, seed=0, target=target)
            for grasp in result.grasps:
                quat = (Rotation.from_matrix(rotation) * Rotation.from_quat(grasp.quat_xyzw)
                        ).as_quat()
                verdict = judge.judge(index, grasp.joint_positions,
                                      rotation @ grasp.position + origin, quat,
                                      preshape_positions=grasp.preshape_positions)
                judged.append(placed.name)
                assert not verdict.wrong_object_touched, (placed.name, verdict.touched)
                assert not verdict.neighbour_hit, (placed.name, verdict.hit)
                assert verdict.fingertips_on_others == 0, placed.name
    if not judged:
        pytest.skip('no object of the layout got a grasp in 20 rounds: no hand to check')


def test_a_point_far_from_every_object_gets_no_object_and_the_distance(manifold,
                                                                       clutter_frame):
    layout, view = clutter_frame
    above = view.to_optical([[0.0, 0.0, 0.6]])[0]  # 60 cm above the table, over the layout
    with GraspPlanner(PlannerConfig(max_rounds=2), manifold=manifold) as planner:
        result = planner.plan(view.cloud, seed=0, target=ObjectTarget(point=tuple(above)))
    assert not result.success and result.reason.startswith('no object: ')
    assert 'nearest of the 2 found' in result.reason
    distance = float(result.reason.split(' m from it')[0].rsplit(' ', 1)[1])
    nearest = min(np.linalg.norm(view.object_points(k) - above, axis=1).min() for k in (0, 1))
    assert distance == pytest.approx(nearest, abs=0.01)


def test_evaluate_clutter_writes_a_record_per_object_and_resumes(tmp_path, manifold):
    out = str(tmp_path / 'clutter')
    options = dict(max_rounds=4, time_budget=20.0, seed=3)
    rows = evaluate_clutter(['milk_box', 'cylinder'], 2, 1, out, **options)
    records = [json.loads(line) for line in open(f'{out}/clutter.jsonl')]
    assert sorted(r['index'] for r in records) == [0, 1]
    assert {r['object'] for r in records} == {'milk_box', 'cylinder'}
    every = rows[-1]
    assert every['object'] == 'all' and every['asked'] == 2
    for record in records:  # a grasp judged is one of the asked object, or none
        assert record['seen_points'] > 100
        assert record['taken'] == record['index'] or not record['planned']
        assert 0.03 - 1e-3 <= record['nearest_gap'] <= 0.15 + 1e-3
        assert record['stable'] <= record['planned']
    table = open(f'{out}/clutter.md').read()
    assert '| all | 2 |' in table and 'wrong object touched' in table
    evaluate_clutter(['milk_box', 'cylinder'], 2, 1, out, **options)  # nothing left to run
    assert len(open(f'{out}/clutter.jsonl').readlines()) == 2
    with pytest.raises(ValueError, match='another --out'):
        evaluate_clutter(['milk_box', 'cylinder'], 3, 1, out, **options)
    with pytest.raises(ValueError, match='--clutter stands'):
        evaluate_clutter(['milk_box'], 1, 1, out, **options)
