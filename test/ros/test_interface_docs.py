from pathlib import Path

from fingertip_grasp_ros.ros.parameters import parameter_declarations

DOCS = Path(__file__).resolve().parents[2] / 'msg_docs' / 'planner_node.md'


def test_every_parameter_is_documented_with_its_default():
    text = DOCS.read_text()
    for name, default, _ in parameter_declarations():
        shown = str(default).lower() if isinstance(default, bool) else str(default)
        assert f'| `{name}` | ' in text and f'| `{shown}` |' in text, name
    for topic in ('`points`', '`grasp/pose`', '`grasp/joint_states`', '`grasp/preshape`',
                  '`grasp/candidates`', '`grasp/markers`', '`plan_grasp`'):
        assert topic in text
