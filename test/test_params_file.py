# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
`softfinger process --params-file` applies exactly the nodes' validation (issue 10, item 15).

Every hostile params file is refused in one line by both the offline processing and the node (or
accepted by both), and nothing hangs, recurses or crashes.
"""
from pathlib import Path
import subprocess
import sys

from conftest import cpu_seconds_of
import pytest
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.node_configs import SolverConfig
from softfinger_ros.logic.params_file import MAX_BYTES, read_params_file
from softfinger_ros.nodes.runtime import one_line, START_UP_ERRORS
from softfinger_ros.nodes.solver_node import SolverNode
from softfinger_ros.nodes.stability_node import StabilityNode
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.process import load_parameters


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
HEAD = '/**:\n  ros__parameters:\n'


def _laughs(levels=9):
    lines = ['    l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels):
        lines.append(f'    l{i}: &l{i} [' + ', '.join([f'*l{i - 1}'] * 9) + ']')
    return HEAD + '\n'.join(lines) + f'\n    hardware_id: *l{levels - 1}\n'


def _param(text):
    return HEAD + ''.join(f'    {line}\n' for line in text.split('\n'))


SOLVER, STABILITY, BOTH = (SolverNode,), (StabilityNode,), (SolverNode, StabilityNode)
REFUSED = [   # (params file, nodes that read the parameter, what the one-line error names)
    (_param('young_modulus: 304000'), BOTH, 'young_modulus must be a double'),      # an int
    (_param('young_modulus: true'), BOTH, 'young_modulus must be a double'),        # a bool
    (_param('young_modulus: 1.0e15'), BOTH, 'young_modulus must be in'),    # a double for rcl
    (_param('young_modulus: 1e15'), BOTH, 'young_modulus must be in'),
    (_param('right_sign: 1.5'), BOTH, 'right_sign must be an integer'),
    (_param('right_sign: true'), BOTH, 'right_sign must be an integer'),
    (_param("frame_id: ''"), SOLVER, 'frame_id must not be empty'),
    (_param('frame_id: 12'), SOLVER, 'frame_id must be a string'),
    (_param('hardware_id: [a, b]'), BOTH, 'hardware_id must be a string'),
    (_param('young_modulus: null'), BOTH, 'young_modulus must be a double'),
    (_param('finger_length: [0.05]'), BOTH, 'finger_length must be a double'),
    (_param('object_offset: [0.0, 0]'), BOTH, 'object_offset must be a list of doubles'),
    (_param('object_offset: [1.797e308, -1.797e308]'), BOTH, 'object_offset'),
    (_param('diagnostics_rate: 0.0'), STABILITY, 'diagnostics_rate must be in'),
    (_param('diagnostics_rate: -1.0'), STABILITY, 'diagnostics_rate must be in'),
    (_param('diagnostics_rate: 1.0e-320'), STABILITY, 'diagnostics_rate must be in'),
    (_param('status_period: 0.0'), SOLVER, 'status_period must be in'),
    (_param('status_period: -1.0'), SOLVER, 'status_period must be in'),
    (_param('tangential_segments: 200'), STABILITY, 'tangential_segments must be in'),
    (_param('moment_segments: 200'), STABILITY, 'moment_segments must be in'),
    (_param('min_angle: 1.0\nmax_angle: 0.5'), BOTH, 'min_angle'),
    ('/**:\n  ros__parameters:\n    - young_modulus\n', BOTH, 'ros__parameters must be a map'),
    ('/**:\n  ros__parameters:\n', BOTH, 'ros__parameters must be a map'),
    ('/**: 3\n', BOTH, 'must be a map'),
    ('- 1\n', BOTH, 'not a ROS 2 params file'),
    (_param('x: &a 1.0\ny: *a'), BOTH, 'aliases are not supported'),
    (_laughs(), BOTH, 'aliases are not supported'),                  # a billion laughs
    (_param('frame_id: ' + '[' * 1500 + ']' * 1500), SOLVER, 'nested deeper than'),
    # rcl reads this as the parameter "frame_id.a.a...", which no node declares; offline the
    # YAML's depth is bounded before it is interpreted, so it is refused there only
    (_param('frame_id: ' + '{a: ' * 1500 + '1' + '}' * 1500), (), 'nested deeper than'),
]


def _offline(capsys, tmp_path, text):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    status = main(['process', str(BUNDLED), str(
        tmp_path / 'out.mcap'), '--params-file', str(path)])
    return status, capsys.readouterr().err, path


def _node_refuses(ros_factory, path, node_class) -> bool:
    """
    Return whether the node refuses the params file for what the file is about.

    The refusal, as its console script prints it (``one_line``), must name the file's first
    parameter or be rcl's parse error of the file: a refusal for anything else is no refusal of
    this file.
    """
    text = Path(path).read_text()
    parameter = text[len(HEAD):].split(':', 1)[0].strip() if text.startswith(HEAD) else None
    try:
        ros = ros_factory(['--ros-args', '--params-file', str(path)])
        ros.add(node_class(context=ros.context))
    except START_UP_ERRORS as error:
        refusal = one_line(error)
        assert (parameter and parameter in refusal
                or "Couldn't parse params file" in refusal), refusal
        return True
    return False


@pytest.mark.parametrize('text, nodes, reason', REFUSED,
                         ids=[f'{i}-{r.split()[0]}' for i, (_, _, r) in enumerate(REFUSED)])
def test_what_a_node_refuses_process_refuses_in_one_line(capsys, tmp_path, ros_factory,
                                                         text, nodes, reason):
    status, err, path = _offline(capsys, tmp_path, text)
    assert status == (2 if 'nested deeper' in reason else 1), err     # 2: refused by a bound
    assert err.count('\n') == 1 and err.startswith('softfinger: error: ') and reason in err, err
    assert len(err) < 400 and not (tmp_path / 'out.mcap').exists(), err
    for node_class in nodes:
        assert _node_refuses(ros_factory, path, node_class), node_class.__name__


@pytest.mark.parametrize('text, expected', [
    (_param('fingertip_radius:\n  a: 1.0'), {}),      # rcl: the parameter "fingertip_radius.a"
    (_param('young_modulus: .inf'), None),             # out of range for both
    ('gripper:\n  solver_node:\n    ros__parameters:\n'
     '      frame_id: other\n', {}),                   # /gripper only
    ('/**:\n  solver_node:\n    ros__parameters:\n      frame_id: nested\n',
     {'frame_id': 'nested'}),
    (_param('frame_id: wild') + '/**/solver_node:\n  ros__parameters:\n    frame_id: specific\n',
     {'frame_id': 'specific'}),                        # node-specific after /** (as rcl)
])
def test_offline_values_are_the_nodes_values(tmp_path, ros_factory, text, expected):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    if expected is None:
        assert _node_refuses(ros_factory, path, SolverNode)
        with pytest.raises(ValueError, match='young_modulus must be in'):
            SolverConfig.from_values(load_parameters(path)[0])
        return
    solver, _ = load_parameters(path)
    SolverConfig.from_values(solver)
    ros = ros_factory(['--ros-args', '--params-file', str(path)])
    node = ros.add(SolverNode(context=ros.context))
    assert solver == parameter_specs.values(node, parameter_specs.SOLVER_PARAMETERS)
    defaults = {s.name: s.default for s in parameter_specs.SOLVER_PARAMETERS}
    assert {k: v for k, v in solver.items() if defaults[k] != v} == expected


def test_an_oversized_params_file_is_refused_unread(tmp_path):
    path = tmp_path / 'huge.yaml'
    path.write_text(HEAD + '    hardware_id: ' + 'x' * MAX_BYTES + '\n')
    with pytest.raises(ValueError, match='more than the'):
        read_params_file(path)


def test_the_shipped_file_gives_every_node_its_own_values():
    solver, stability = load_parameters(ROOT / 'config' / 'softfinger.yaml')
    assert solver == {s.name: s.default for s in parameter_specs.SOLVER_PARAMETERS}
    assert stability == {s.name: s.default for s in parameter_specs.STABILITY_PARAMETERS}
    SolverConfig.from_values(solver)
    parameter_specs.check_values(stability, parameter_specs.STABILITY_PARAMETERS)


# ---- issue 25 section 4: a node reads --params-file with the bounded reader before rcl ------
HOSTILE = {   # file content, the line the node answers with after '<file>: '
    'nested brackets': ('[' * 100_000 + ']' * 100_000 + '\n',
                        'nested deeper than 16 levels at line 1'),
    'a 100,000-value list': (HEAD + '    hardware_id: [' + ', '.join(['0'] * 100_000) + ']\n',
                             'more than the 10000 elements (values, maps and lists) it may '
                             'have, at line 3'),
}


def _node_run(executable, *args, timeout=120):
    """Return the run of ``executable`` and its CPU seconds (:func:`conftest.cpu_seconds_of`)."""
    return cpu_seconds_of(lambda: subprocess.run(
        [str(Path(sys.executable).parent / executable), *map(str, args)],
        capture_output=True, text=True, timeout=timeout))


@pytest.mark.parametrize('hostile', list(HOSTILE))
@pytest.mark.parametrize('executable', ['solver_node', 'stability_node', 'manipulation_node',
                                        'gripper_sim'])
def test_a_node_answers_a_hostile_params_file_in_one_line_at_once(tmp_path, executable,
                                                                  hostile):
    text, reason = HOSTILE[hostile]
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    assert params.stat().st_size < MAX_BYTES
    _, startup = _node_run(executable, '-h')     # imports and argument parsing, on this machine
    done, seconds = _node_run(executable, '--ros-args', '--params-file', params)
    assert done.returncode == 1, done.stderr
    assert done.stderr == f'{executable}: error: {params}: {reason}\n'
    assert done.stdout == ''
    # CPU, not wall time: on a loaded machine a start-up's wall time stretches by the waits for
    # a core, its CPU does not
    assert seconds < startup + 2.0, (seconds, startup)


# ---- issue 28 section 5: the diagnostic aggregator's analyzers for the package's statuses ---
def test_the_diagnostic_aggregator_config_groups_every_status_once():
    from softfinger_ros.logic.residual_status import RESIDUAL_STATUS_NAME
    from softfinger_ros.logic.solver_statuses import ENERGY_WELL_STATUS_NAME, SOLVER_STATUS_NAME
    from softfinger_ros.logic.stability_statuses import FAMILY_STATUS_NAMES
    from softfinger_ros.nodes.manipulation_node import MANIPULATION_STATUS_NAME

    sections = read_params_file(ROOT / 'config' / 'diagnostic_aggregator.yaml')
    assert [name for name, _ in sections] == ['analyzers']     # the aggregator node's name
    params = sections[0][1]
    assert isinstance(params.pop('path'), str)
    analyzers: dict[str, dict] = {}
    for key, value in params.items():        # dotted: <analyzer>.<field>
        analyzer, _, field = key.partition('.')
        analyzers.setdefault(analyzer, {})[field] = value
    for analyzer, fields in analyzers.items():
        assert fields['type'] == 'diagnostic_aggregator/GenericAnalyzer', analyzer
        assert isinstance(fields['path'], str) and fields['path'], analyzer
        assert isinstance(fields['timeout'], float) and fields['timeout'] > 0, analyzer
        assert set(fields) == {'type', 'path', 'contains', 'timeout'}, analyzer
        assert all(isinstance(c, str) for c in fields['contains']), analyzer
    names = [ENERGY_WELL_STATUS_NAME, SOLVER_STATUS_NAME, *FAMILY_STATUS_NAMES,
             RESIDUAL_STATUS_NAME, MANIPULATION_STATUS_NAME]
    for prefix in ('stability_node', 'left_hand/stability_node', 'manipulation_node'):
        for name in names:      # as published: '<node label>: <check>'
            status = f'{prefix}: {name}'
            takers = [a for a, f in analyzers.items() if any(c in status for c in f['contains'])]
            assert len(takers) == 1, (status, takers)
    contains = [c for f in analyzers.values() for c in f['contains']]
    assert sorted(contains) == sorted(f': {name}' for name in names)   # none matches nothing
