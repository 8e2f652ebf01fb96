# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
r"""
Every ```bash and ```python block of README.md and docs/*.md runs, so the docs cannot rot.

The convention (also in docs/index.md):

- A ```bash or ```python fenced block is run; any other block (```text for apt-only
  `ros2`/`colcon` lines, ```yaml, a bare ```) is not.
- A bash block runs as one ``bash -euo pipefail`` script, a python block as one script of the
  venv's python, from the repository root, with the venv's ``bin/`` first on PATH (what
  ``source scripts/setup_env.sh`` gives), in this test run's own ROS domain, and must exit 0
  within ``timeout`` (default 600 s).
- A bash block whose commands start a node (``solver_node``, ``stability_node``,
  ``manipulation_node``, ``gripper_sim``, or ``python -m softfinger_ros.nodes.<name>``) is
  long-running: its commands (a line, with its ``\`` continuations) run side by side, as in
  separate terminals; every started node must join the ROS graph within ``timeout``, then each
  gets SIGINT (Ctrl-C) and must exit 0.
- An HTML comment right before the fence tunes the block:
  ``<!-- docs-test: timeout=SECONDS -->``, or ``<!-- docs-test: skip REASON -->`` (not run; the
  reason is required and shown as the skip reason).
- The line ``bash scripts/test.sh`` is never run: it is the suite that runs this test.
- A command of ``RUN_ELSEWHERE`` is left to the test named there, which runs it (the same words,
  checked here, with more checks of its output): README's ``bash scripts/demo.sh`` is
  test_bag_live's ``test_pipeline_main_command`` (one run of the demo instead of two).
"""
from __future__ import annotations

from dataclasses import dataclass
import inspect
import os
from pathlib import Path
import re
import signal
import subprocess
import sys

from conftest import PROCESS_TIMEOUT
import pytest


ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
SUITE = 'bash scripts/test.sh'
# command -> (module, test, the module's name of the command that test runs, as arguments)
RUN_ELSEWHERE = {'bash scripts/demo.sh': ('test_bag_live', 'test_pipeline_main_command',
                                          'MAIN_COMMAND')}
DEFAULT_TIMEOUT = 600.0
NODES = 'solver_node|stability_node|manipulation_node|gripper_sim'
NODE_COMMAND = re.compile(rf'^(?:({NODES})\b|python3? -m softfinger_ros\.nodes\.({NODES})\b)')
LANGUAGES = ('bash', 'python')
FENCE = re.compile(r'^(?P<indent>[ \t]*)```(?P<lang>[\w+-]*)[ \t]*$')
MARKER = re.compile(r'^\s*<!--\s*docs-test:\s*(?P<body>.*?)\s*-->\s*$')


@dataclass
class Block:
    page: Path
    line: int           # of the opening fence, 1-based
    code: str
    lang: str = 'bash'
    timeout: float = DEFAULT_TIMEOUT
    skip: str = ''

    @property
    def id(self) -> str:  # noqa: A003 (the pytest id of the block)
        page = self.page.relative_to(ROOT) if self.page.is_relative_to(ROOT) else self.page.name
        return f'{page}:{self.line}'


def runnable_blocks(page: Path) -> list[Block]:
    """Return the ```bash and ```python blocks of a page, each with its marker comment."""
    lines = page.read_text().splitlines()
    blocks, i = [], 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines))
                    if lines[j].strip() == '```'), None)
        assert end is not None, f'{page}:{i + 1}: unclosed code fence'
        if fence['lang'] in LANGUAGES:
            indent = len(fence['indent'])
            block = Block(page, i + 1, '\n'.join(line[indent:] for line in lines[i + 1:end]),
                          fence['lang'])
            marker = MARKER.match(lines[i - 1]) if i > 0 else None
            if marker:
                _apply_marker(block, marker['body'])
            blocks.append(block)
        i = end + 1
    return blocks


def _apply_marker(block: Block, body: str) -> None:
    where = f'{block.id}: docs-test marker {body!r}'
    if body.startswith('skip'):
        block.skip = body[len('skip'):].strip()
        assert block.skip, f'{where}: a skip needs a reason'
    elif body.startswith('timeout='):
        block.timeout = float(body[len('timeout='):])
    else:
        raise AssertionError(f"{where}: unknown (use 'skip REASON' or 'timeout=SECONDS')")


def commands(code: str) -> list[str]:
    """
    Return the block's commands.

    Lines joined over trailing backslashes; comments, blanks and the suite's own entry point
    left out.
    """
    out, current = [], ''
    for raw in code.splitlines():
        current += raw
        if current.endswith('\\'):
            current = current[:-1] + ' '
            continue
        text = current.strip()
        current = ''
        if not text or text.startswith('#'):
            continue
        command = text.split(' #', 1)[0].strip()
        if command != SUITE and command not in RUN_ELSEWHERE:
            out.append(command)
    return out


def run_elsewhere(code: str) -> list[str]:
    """Return the block's commands of ``RUN_ELSEWHERE``, each as its test's pytest id."""
    found = {line.split(' #', 1)[0].strip() for line in code.splitlines()} & set(RUN_ELSEWHERE)
    return [f'{RUN_ELSEWHERE[c][0]}.py::{RUN_ELSEWHERE[c][1]}' for c in sorted(found)]


def all_blocks() -> list[Block]:
    return [block for page in PAGES for block in runnable_blocks(page)]


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env['PATH'] = f"{Path(sys.prefix) / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env['MPLBACKEND'] = 'Agg'
    return env


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=PROCESS_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def run_foreground(block: Block, script: list[str]) -> None:
    command = ([sys.executable, '-c', block.code] if block.lang == 'python'
               else ['bash', '-euo', 'pipefail', '-c', '\n'.join(script)])
    done = subprocess.run(command, cwd=ROOT, env=environment(), capture_output=True, text=True,
                          timeout=block.timeout, start_new_session=True)
    assert done.returncode == 0, (f'{block.id}: exit {done.returncode}\n{block.code}\n'
                                  f'--- stderr ---\n{done.stderr[-3000:]}')


def node_names(command: str) -> str:
    """Return the node name a node command starts (``__node:=`` if given)."""
    match = NODE_COMMAND.match(command)
    name = match[1] or match[2]
    renamed = re.search(r'__node:=(\S+)', command)
    return renamed[1] if renamed else name


def run_nodes(block: Block, script: list[str], ros) -> None:
    """Every command side by side; SIGINT once every node joined the graph; all must exit 0."""
    env = environment()
    procs = [subprocess.Popen(['bash', '-euo', 'pipefail', '-c', f'exec {command}'], cwd=ROOT,
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True, start_new_session=True) for command in script]
    wanted = sorted(node_names(c) for c in script if NODE_COMMAND.match(c))
    observer = ros.node('docs_commands_observer')
    try:
        def up():
            running = sorted(n for n, _ in observer.get_node_names_and_namespaces()
                             if n in wanted)
            return running == wanted or any(p.poll() is not None for p in procs)
        joined = ros.spin_until(up, timeout=block.timeout)
        exited = [(c, p.returncode) for c, p in zip(script, procs) if p.poll() is not None]
        assert not exited, f'{block.id}: exited before the nodes were up: {exited}'
        assert joined, (f'{block.id}: {wanted} not all in the ROS graph after {block.timeout} s: '
                        f'{sorted(n for n, _ in observer.get_node_names_and_namespaces())}')
    finally:
        for proc in procs:
            _stop(proc)
    for command, proc in zip(script, procs):
        err = proc.stderr.read()
        assert proc.returncode == 0, (f'{block.id}: {command!r} exit {proc.returncode}\n'
                                      f'{err[-3000:]}')


BLOCKS = all_blocks()


def test_the_docs_have_commands_to_run():
    assert len(BLOCKS) >= 3 and any(b.page.name == 'README.md' for b in BLOCKS)
    started = {node_names(c) for b in BLOCKS if b.lang == 'bash' and not b.skip
               for c in commands(b.code) if NODE_COMMAND.match(c)}
    assert started == set(NODES.split('|'))                  # every node's command is run
    assert any(b.page.name == 'manipulation.md' and b.lang == 'python' and not b.skip
               for b in BLOCKS)


@pytest.mark.parametrize('block', [pytest.param(b, marks=pytest.mark.timeout(b.timeout + 60))
                                   for b in BLOCKS], ids=[b.id for b in BLOCKS])
def test_docs_command_runs(block, ros):
    if block.skip:
        pytest.skip(block.skip)
    if block.lang == 'python':
        return run_foreground(block, [])
    script = commands(block.code)
    if not script:
        elsewhere = ''.join(f'; the rest is run by {test}' for test in run_elsewhere(block.code))
        pytest.skip(f'{block.id}: nothing to run but `{SUITE}`, the suite itself{elsewhere}')
    starts_nodes = [c for c in script if NODE_COMMAND.match(c)]
    if starts_nodes:
        assert len(starts_nodes) == len(script), (
            f'{block.id}: a block that starts nodes must hold only node commands '
            f'(run side by side), got {script}')
        run_nodes(block, script, ros)
    else:
        run_foreground(block, script)


def test_a_command_left_to_another_test_is_what_that_test_runs():
    import importlib
    import shlex

    for command, (module, test, name) in RUN_ELSEWHERE.items():
        assert any(f'{module}.py::{test}' in run_elsewhere(b.code)
                   for b in BLOCKS if b.lang == 'bash' and not b.skip), (
            f'{command!r} is in no docs block any more: drop it from RUN_ELSEWHERE')
        runner = importlib.import_module(module)
        assert callable(getattr(runner, test, None)), f'{module}.py has no {test}'
        assert tuple(getattr(runner, name)) == tuple(shlex.split(command)), (module, name)
        # the test runs that very constant, not a copy of it
        source = inspect.getsource(getattr(runner, test))
        assert re.search(rf'\[\*{name}\b', source), f'{module}.{test} does not run {name}'
    assert run_elsewhere('bash scripts/demo.sh   # the main job\nbash scripts/test.sh') == [
        'test_bag_live.py::test_pipeline_main_command']


def test_block_parser_follows_the_convention(tmp_path):
    page = tmp_path / 'page.md'
    page.write_text('intro\n```text\nros2 run x y\n```\n<!-- docs-test: timeout=5 -->\n'
                    '```bash\n# comment\nsolver_node --ros-args \\\n    -r __node:=a  # trailing\n'
                    'bash scripts/test.sh\n```\n\n  ```bash\n  echo indented\n  ```\n'
                    '<!-- docs-test: skip needs a gripper -->\n```bash\nfalse\n```\n'
                    '```python\nprint(1)\n```\n```yaml\na: 1\n```\n')
    first, second, third, fourth = runnable_blocks(page)
    assert (first.line, first.timeout, second.line, third.skip) == (6, 5.0, 13, 'needs a gripper')
    assert (fourth.lang, fourth.code, first.lang) == ('python', 'print(1)', 'bash')
    assert commands(first.code) == ['solver_node --ros-args      -r __node:=a']
    assert node_names(commands(first.code)[0]) == 'a'
    assert commands(second.code) == ['echo indented']
