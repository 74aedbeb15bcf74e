"""The node's documented interface is the node's: the parameter table and the parameters file
are exactly what the declarations generate, and every topic and service is described."""
from pathlib import Path

from fingertip_grasp_ros.ros.parameters import parameter_table, parameters_yaml

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / 'msg_docs' / 'planner_node.md'
BEGIN, END = '<!-- parameters: begin -->', '<!-- parameters: end -->'


def test_the_parameter_table_is_the_generated_one():
    documented = DOCS.read_text().split(BEGIN)[1].split(END)[0].strip()
    assert documented == parameter_table().strip(), (
        'msg_docs/planner_node.md is out of date: run scripts/generate_interface_files.py')


def test_the_parameters_file_is_the_generated_one():
    assert (ROOT / 'config' / 'planner.yaml').read_text() == parameters_yaml(), (
        'config/planner.yaml is out of date: run scripts/generate_interface_files.py')


def test_every_topic_service_action_and_reason_is_documented():
    from fingertip_grasp_ros.ros.plan_jobs import REASONS
    text = DOCS.read_text()
    for name in ('`points`', '`/tf`', '`/tf_static`', '`grasp/pose`', '`grasp/joint_states`',
                 '`grasp/preshape`', '`grasp/candidates`', '`grasp/markers`', '`grasp/moveit`',
                 '`plan_grasp`',
                 '`scene/objects`', '`scene/markers`', '`target_point`', '`approach_direction`',
                 '`palm_box_min`', '`up`', '`grasps[i].trajectory`', '`grasps[i].palm_path`',
                 '`plan_grasp_typed`', '`reset_fusion`',
                 '`fingertip_grasp_interfaces/action/PlanGrasp`',
                 'fastdds_large_clouds.xml', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        assert name in text, name
    for name, value in REASONS.items():
        assert f'| `{name}` | {value} |' in text, name
