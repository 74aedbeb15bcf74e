"""The package's layers, read from the imports of every product module (its AST, nothing run).

Arrows point down only: ``tools -> {ros, sim} -> core``, ros and sim never import each other,
and inside core each sub-package imports only down (or into ``geometry`` and the core-wide
foundations); ``core.planner`` sits on top of them all. The import graph has no cycles.
"""
from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = 'fingertip_grasp_ros'
PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1] / PACKAGE

#: Modules of core that every layer may import; they import nothing of the package.
FOUNDATIONS = {'tunables', 'stopping', 'cache_dir', 'second_core', 'worker_process'}

#: What each room may import, besides itself.
ALLOWED = {
    'core.foundation': set(),
    'core.geometry': {'core.foundation'},
    'core.hand': {'core.foundation', 'core.geometry'},
    'core.perception': {'core.foundation', 'core.geometry'},
    'core.grasp': {'core.foundation', 'core.geometry', 'core.hand'},
    'core.space': {'core.foundation', 'core.geometry', 'core.hand', 'core.grasp'},
    'core.planner': {'core.foundation', 'core.geometry', 'core.hand', 'core.perception',
                     'core.grasp', 'core.space'},
    'sim': {'core'},
    'ros': {'core'},
    'tools': {'core', 'sim', 'ros'},
    'package': {'core'},
}


def room(module: str) -> str:
    """The layer (or core sub-package) that ``module`` (dotted, under the package) belongs to."""
    parts = module.split('.')[1:]
    if not parts:
        return 'package'
    if parts[0] != 'core':
        return parts[0]
    if len(parts) == 1:
        return 'core.foundation'
    if parts[1] in FOUNDATIONS:
        return 'core.foundation'
    if parts[1].startswith('planner'):
        return 'core.planner'
    return 'core.' + parts[1]


def permitted(source: str, target: str) -> bool:
    """Whether the room of module ``source`` may import the room of module ``target``."""
    source_room, target_room = room(source), room(target)
    if source_room == target_room:
        return True
    allowed = ALLOWED[source_room]
    return target_room in allowed or target_room.split('.')[0] in allowed


def imports_of(module: str, text: str, is_package: bool = False) -> set[str]:
    """The package's modules that the source ``text`` of ``module`` imports (any depth, also
    inside functions), resolved to dotted names."""
    found = set()
    base = module.split('.') if is_package else module.split('.')[:-1]
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names
                         if alias.name.split('.')[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = '.'.join(base[:len(base) - node.level + 1] + (
                    [node.module] if node.module else []))
            else:
                stem = node.module or ''
            if stem.split('.')[0] != PACKAGE:
                continue
            found.add(stem)
            # ``from package.core.hand import barrett`` names a module, not an attribute.
            for alias in node.names:
                candidate = f'{stem}.{alias.name}'
                if module_path(candidate) is not None:
                    found.add(candidate)
    return found


def module_path(module: str) -> pathlib.Path | None:
    relative = pathlib.Path(*module.split('.')[1:])
    for path in (PACKAGE_DIR / relative.with_suffix('.py'), PACKAGE_DIR / relative / '__init__.py'):
        if path.is_file():
            return path
    return None


def product_modules() -> dict[str, tuple[str, bool]]:
    """Every module of the package: dotted name -> (source text, is a package)."""
    modules = {}
    for path in sorted(PACKAGE_DIR.rglob('*.py')):
        relative = path.relative_to(PACKAGE_DIR.parent).with_suffix('')
        parts = list(relative.parts)
        is_package = parts[-1] == '__init__'
        if is_package:
            parts = parts[:-1]
        modules['.'.join(parts)] = (path.read_text(), is_package)
    return modules


def import_graph(modules: dict[str, tuple[str, bool]]) -> dict[str, set[str]]:
    graph = {}
    for name, (text, is_package) in modules.items():
        targets = imports_of(name, text, is_package)
        # Importing ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` too; those are not arrows.
        graph[name] = {t for t in targets if t != name and not name.startswith(t + '.')
                       and t != PACKAGE and t in modules}
    return graph


def violations(graph: dict[str, set[str]]) -> list[str]:
    """Arrows that point up or sideways where the layers forbid it."""
    bad = []
    for source, targets in graph.items():
        for target in sorted(targets):
            if room(target).startswith('core') and room(source).startswith('core') \
                    and target.count('.') == 2 and module_path(target).name == '__init__.py':
                continue  # a sub-package's own __init__ holds no code to depend on
            if not permitted(source, target):
                bad.append(f'{source} ({room(source)}) imports {target} ({room(target)})')
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Import cycles, each as the list of modules around it."""
    found, state, stack = [], {}, []

    def visit(node):
        state[node] = 'open'
        stack.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 'open':
                found.append(stack[stack.index(target):] + [target])
            elif target not in state:
                visit(target)
        stack.pop()
        state[node] = 'done'

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return found


@pytest.fixture(scope='module')
def graph():
    return import_graph(product_modules())


def test_every_import_points_down_the_layers(graph):
    assert len(graph) > 50, 'the walk found too few modules to be the package'
    assert violations(graph) == []


def test_every_import_of_the_package_names_a_module_that_exists():
    modules = product_modules()
    missing = [f'{name} imports {target}' for name, (text, is_package) in modules.items()
               for target in sorted(imports_of(name, text, is_package))
               if target != PACKAGE and target not in modules]
    assert missing == []


def test_the_import_graph_has_no_cycles(graph):
    assert cycles(graph) == []


def test_core_is_cut_into_the_rooms_of_the_flow(graph):
    rooms = {room(name) for name in graph if name.startswith(PACKAGE + '.core.')}
    assert {'core.geometry', 'core.perception', 'core.hand', 'core.grasp', 'core.space',
            'core.planner', 'core.foundation'} <= rooms


@pytest.mark.parametrize('source, planted, why', [
    ('fingertip_grasp_ros.core.geometry.cloud', 'fingertip_grasp_ros.core.space.search', 'up'),
    ('fingertip_grasp_ros.core.hand.barrett', 'fingertip_grasp_ros.core.perception.scene',
     'sideways'),
    ('fingertip_grasp_ros.core.grasp.quality', 'fingertip_grasp_ros.core.planner', 'up'),
    ('fingertip_grasp_ros.core.perception.scene', 'fingertip_grasp_ros.ros.messages', 'out of core'),
    ('fingertip_grasp_ros.sim.scanner', 'fingertip_grasp_ros.ros.bags', 'ros and sim'),
    ('fingertip_grasp_ros.ros.bags', 'fingertip_grasp_ros.tools.cli', 'up'),
])
def test_a_planted_bad_import_is_caught(graph, source, planted, why):
    modules = product_modules()
    text, is_package = modules[source]
    # Planted inside a function, where a lazy import would hide from a module-level scan.
    modules[source] = (text + f'\n\ndef _planted():\n    import {planted}\n', is_package)
    bad = violations(import_graph(modules))
    assert any(line.startswith(source + ' ') and planted in line for line in bad), (why, bad)


def test_a_planted_cycle_is_caught():
    modules = product_modules()
    source = 'fingertip_grasp_ros.core.geometry.mesh'
    text, is_package = modules[source]
    modules[source] = (text + '\nfrom fingertip_grasp_ros.core.geometry import cloud\n',
                       is_package)
    assert any(source in cycle for cycle in cycles(import_graph(modules)))


def test_relative_imports_are_resolved_as_the_interpreter_does():
    found = imports_of('fingertip_grasp_ros.core.hand.reachability',
                       'from ..geometry.rigid import x\nfrom . import barrett\n')
    assert found >= {'fingertip_grasp_ros.core.geometry.rigid',
                     'fingertip_grasp_ros.core.hand.barrett'}


def test_test_modules_share_helpers_only_through_helper_modules():
    # A test module imported by another runs its tests' module-level set-up twice and ties
    # the two together; shared helpers live in one helper module per layer.
    test_dir = PACKAGE_DIR.parent / 'test'
    offenders = []
    for path in sorted(test_dir.rglob('test_*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ''] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f'{path.name} imports {name}' for name in names
                          if name.split('.')[-1].startswith('test_')]
    assert offenders == []
