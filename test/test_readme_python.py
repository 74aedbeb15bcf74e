"""The README's Python examples parse, and every name they import from the package exists."""
import ast
import importlib
import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'


def test_the_readmes_python_examples_import_what_the_package_has():
    blocks = re.findall(r'```python\n(.*?)```', README.read_text(), flags=re.S)
    assert len(blocks) >= 2  # the planner's example and the typed service client
    imported = []
    for block in blocks:
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.ImportFrom) and node.module.startswith('fingertip_grasp_ros'):
                module = importlib.import_module(node.module)
                imported += [alias.name for alias in node.names]
                missing = [a.name for a in node.names if not hasattr(module, a.name)]
                assert not missing, f'{node.module} has no {missing}'
    assert 'moveit_grasps' in imported and 'GraspPlanner' in imported
