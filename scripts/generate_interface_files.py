"""Regenerate config/planner.yaml and the parameter table of msg_docs/planner_node.md from
PlannerConfig and the node's own parameters (tests check both stay in sync).

    .venv/bin/python scripts/generate_interface_files.py
"""
from pathlib import Path

from fingertip_grasp_ros.ros.parameters import parameter_declarations

ROOT = Path(__file__).resolve().parents[1]
KINDS = {1: 'bool', 2: 'int', 3: 'double'}
BEGIN, END = '<!-- parameters: begin -->', '<!-- parameters: end -->'


def shown(value) -> str:
    return ('true' if value else 'false') if isinstance(value, bool) else repr(value)


def in_yaml(value) -> str:
    text = shown(value)
    if isinstance(value, float) and 'e' in text and '.' not in text:
        text = text.replace('e', '.0e')  # YAML 1.1 reads 1e-11 as a string, 1.0e-11 as a float
    return text


def main() -> None:
    lines = ['# planner_node parameters with their defaults, generated from PlannerConfig by',
             '# scripts/generate_interface_files.py (test/ros/test_parameters.py checks it).',
             '# Use: ros2 run fingertip_grasp_ros planner_node --ros-args --params-file '
             '<this file>', 'planner_node:', '  ros__parameters:']
    rows = ['| name | type | default | valid | meaning |', '|---|---|---|---|---|']
    for name, default, descriptor in parameter_declarations():
        text, _, valid = descriptor.description.partition('; ')
        read_only = ' (read-only)' if descriptor.read_only else ''
        lines += [f'    # {descriptor.description}{read_only}', f'    {name}: {in_yaml(default)}']
        rows.append(f'| `{name}` | {KINDS[descriptor.type]} | `{shown(default)}` | '
                    f'{valid or "true / false"} | {text}{read_only} |')
    (ROOT / 'config' / 'planner.yaml').write_text('\n'.join(lines) + '\n')
    docs = ROOT / 'msg_docs' / 'planner_node.md'
    text = docs.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    docs.write_text(head + BEGIN + '\n' + '\n'.join(rows) + '\n' + END + tail)


if __name__ == '__main__':
    main()
