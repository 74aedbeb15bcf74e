"""Commands print what they are asked for, not pybullet's build banner; a bad option is named
as the user typed it."""
import ast
import pathlib
import subprocess
import sys

from fingertip_grasp_ros.tools.cli import main

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[2] / 'fingertip_grasp_ros'
QUIET_IMPORT = 'fingertip_grasp_ros.core.hand.bullet'


def test_a_command_that_loads_pybullet_prints_no_build_banner():
    # A fresh process through pipes (block-buffered C stdio): the import in it is the first.
    code = ('import fingertip_grasp_ros.sim.grasp_scene, pybullet; '
            'print("connected" if pybullet.connect(pybullet.DIRECT) >= 0 else "no")')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout == 'connected\n'
    assert 'pybullet build time' not in result.stderr
    objects = subprocess.run([str(pathlib.Path(sys.executable).with_name('fingertip-grasp')),
                              'objects'], capture_output=True, text=True, timeout=120)
    assert objects.returncode == 0 and 'bunny' in objects.stdout
    assert 'build time' not in objects.stdout + objects.stderr


def test_every_module_imports_pybullet_through_the_quiet_import():
    loud = []
    for path in PACKAGE_DIR.rglob('*.py'):
        module = '.'.join(path.relative_to(PACKAGE_DIR.parent).with_suffix('').parts)
        if module == QUIET_IMPORT:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [alias.name for alias in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) else []
            loud += [f'{module}: import {name}' for name in names if name == 'pybullet']
    assert not loud


def test_a_bad_planner_option_is_named_as_typed(capsys):
    assert main(['plan', '--object', 'mug', '--grasps', '0']) == 2
    err = capsys.readouterr().err
    assert '--grasps must be an integer in [1, 100], got 0' in err
    assert 'grasp_count' not in err and 'PlannerConfig' not in err
    assert main(['plan', '--object', 'mug', '--max-rounds', '0']) == 2
    assert '--max-rounds must be' in capsys.readouterr().err
