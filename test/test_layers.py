# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The layers: every import points down, the offline tools load no rclpy, the docs list every module.

Layers, bottom first (docs/model.md, "Code layout"): ``contract`` and ``core`` (0), ``io`` (1),
``logic`` (2), ``nodes`` (3), ``tools`` (4). A module may import its own layer and the layers
below; the four nodes never import one another.
"""

import ast
from pathlib import Path
import re
import subprocess
import sys

import pytest


ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'softfinger_ros'
LEVELS = {'contract': 0, 'core': 0, 'io': 1, 'logic': 2, 'nodes': 3, 'tools': 4}
NODES = {'solver_node', 'stability_node', 'manipulation_node', 'gripper_sim'}
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'geometry_msgs', 'std_msgs',
               'diagnostic_msgs', 'trajectory_msgs', 'visualization_msgs', 'builtin_interfaces',
               'rosgraph_msgs', 'softfinger_msgs')


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        yield '.'.join(parts), path


def _imports(path: Path, module: str):
    """Yield (line, imported module) of every import statement, relative ones resolved."""
    package = module if path.name == '__init__.py' else module.rpartition('.')[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                name = '.'.join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            yield node.lineno, name
            for alias in node.names:     # ``from softfinger_ros.io import cdr`` imports a module
                yield node.lineno, f'{name}.{alias.name}'


def _layer(module: str):
    """Return (layer name, level) of a package module, None for the package root."""
    parts = module.split('.')
    if len(parts) < 2:
        return None
    return parts[1], LEVELS[parts[1]]


def _package_modules():
    return {module for module, _ in _modules()}


def test_every_module_is_in_a_layer():
    for module, _ in _modules():
        if module != 'softfinger_ros':
            assert module.split('.')[1] in LEVELS, f'{module} is in no layer'


def test_imports_point_down_only():
    known = _package_modules()
    wrong = []
    for module, path in _modules():
        own = _layer(module)
        if own is None:
            continue
        for line, imported in _imports(path, module):
            if imported not in known or imported == 'softfinger_ros':
                continue
            target = _layer(imported)
            if target is None:
                continue
            if target[1] > own[1] or (target[1] == own[1] and target[0] != own[0]):
                wrong.append(f'{path.relative_to(ROOT)}:{line} ({own[0]}) imports {imported}')
            leaf = module.rpartition('.')[2]
            if own[0] == 'nodes' and leaf in NODES and imported.rpartition('.')[2] in NODES \
                    and imported != module:
                wrong.append(f'{path.relative_to(ROOT)}:{line}: a node imports {imported}')
    assert not wrong, '\n'.join(wrong)


def test_contract_and_core_import_no_ros_and_contract_is_a_leaf():
    wrong = []
    for module, path in _modules():
        layer = _layer(module)
        if layer is None or layer[0] not in ('contract', 'core'):
            continue
        for line, imported in _imports(path, module):
            top = imported.split('.')[0]
            if top in ROS_MODULES:
                wrong.append(f'{path.relative_to(ROOT)}:{line} imports {imported}')
            if layer[0] == 'contract' and top == 'softfinger_ros':
                wrong.append(f'{path.relative_to(ROOT)}:{line}: the contract imports {imported}')
    assert not wrong, '\n'.join(wrong)


def test_no_two_modules_import_each_other():
    """Issue 27 section 4: no import cycle, a function's own imports counted too."""
    modules = dict(_modules())
    graph = {m: sorted({i for _, i in _imports(p, m) if i in modules and i != m})
             for m, p in modules.items()}
    cycles, done = [], set()
    for start in graph:         # depth-first, the path so far on the stack
        stack = [(start, iter(graph[start]))]
        path = [start]
        while stack:
            module, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                done.add(module)
            elif child in path:
                cycles.append(' -> '.join(path[path.index(child):] + [child]))
            elif child not in done:
                stack.append((child, iter(graph[child])))
                path.append(child)
    assert not cycles, '\n'.join(sorted(set(cycles)))


def test_no_layer_below_nodes_imports_rclpy():
    wrong = [f'{path.relative_to(ROOT)}:{line} imports {imported}'
             for module, path in _modules()
             if (_layer(module) or ('', 0))[1] < LEVELS['nodes']
             for line, imported in _imports(path, module) if imported.split('.')[0] == 'rclpy']
    assert not wrong, '\n'.join(wrong)


@pytest.mark.parametrize('module', [
    'softfinger_ros.tools.cli', 'softfinger_ros.tools.process', 'softfinger_ros.tools.info',
    'softfinger_ros.tools.plot', 'softfinger_ros.tools.animate', 'softfinger_ros.tools.make_bag',
    'softfinger_ros.tools.fingertip_figure', 'softfinger_ros.tools.stability_figures',
    'softfinger_ros.tools.design', 'softfinger_ros.tools.design_plot',
    'softfinger_ros.tools.calibrate', 'softfinger_ros.tools.recording',
    'softfinger_ros.tools.calibration_plots', 'softfinger_ros.tools.synthetic_recording'])
def test_offline_tools_load_no_rclpy(module):
    code = (f'import sys, {module}\n'
            "loaded = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.'))\n"
            'print(loaded)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]'


def test_code_layout_table_lists_every_module():
    text = (ROOT / 'docs' / 'model.md').read_text()
    table = text[text.index('## Code layout'):]
    listed = set(re.findall(r'`(softfinger_ros/[\w/]+\.py)`', table))
    present = {str(path.relative_to(ROOT)) for _, path in _modules() if path.name != '__init__.py'}
    assert present - listed == set(), ('not in docs/model.md: '
                                       + ', '.join(sorted(present - listed)))
    assert listed - present == set(), 'no such module: ' + ', '.join(sorted(listed - present))
