# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Files the tools refuse in one line, with exit status 2, reading and writing nothing (issue 19).

An output that is an input (items 7), chunks that claim more than a bound (8), YAML nested
deeper than a bound, devices and FIFOs (9), messages a user sees bounded (10). Each case runs
the ``softfinger`` command and checks its exact line, its status and that nothing was written.
"""
import hashlib
import os
from pathlib import Path
import stat
import struct
import subprocess
import sys
import tracemalloc
import zlib

from conftest import cpu_seconds_of
import lz4.frame
import pytest
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader, MAX_CHUNK_BYTES
from softfinger_ros.io.bag_writer import McapWriter
from softfinger_ros.tools.cli import main, MESSAGE_LIMIT
from softfinger_ros.tools.make_bag import make_swing_bag
import zstandard


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
SOFTFINGER = str(Path(sys.executable).parent / 'softfinger')
MAGIC = b'\x89MCAP0\r\n'


def _run(capsys, *args):
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _files(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


# ---- item 7: an output that is the input is refused, for every tool that writes -------------

def _outputs_bag(tmp_path):
    outputs = tmp_path / 'outputs.mcap'
    assert main(['process', str(BUNDLED), str(outputs)]) == 0
    return outputs


@pytest.mark.parametrize('case', ['same path', 'hard link', 'symlink', 'partial path',
                                  'params file', 'plot figure', 'animate still'])
def test_an_output_that_is_an_input_is_refused_and_left_alone(tmp_path, capsys, case):
    bag = tmp_path / 'in.mcap'
    bag.write_bytes(BUNDLED.read_bytes())
    if case in ('plot figure', 'animate still'):
        name = 'fig10.png' if case == 'plot figure' else 'grasp.png'
        (tmp_path / name).write_bytes(_outputs_bag(tmp_path).read_bytes())
        (tmp_path / 'outputs.mcap').unlink()
        bag = tmp_path / name
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    marker_rate: 0.0\n')
    capsys.readouterr()
    if case == 'hard link':
        os.link(bag, tmp_path / 'link.mcap')
    if case == 'symlink':
        (tmp_path / 'link.mcap').symlink_to(bag)
    if case == 'partial path':       # x.mcap's partial output (x.partial.mcap) is the input
        bag = bag.rename(tmp_path / 'x.partial.mcap')
    args, output, what, same = {
        'same path': (['process', bag, bag], bag, 'the output', ''),
        'hard link': (['process', bag, tmp_path / 'link.mcap'], tmp_path / 'link.mcap',
                      'the output', f' ({bag}, the same file)'),
        'symlink': (['process', bag, tmp_path / 'link.mcap'], tmp_path / 'link.mcap',
                    'the output', f' ({bag}, the same file)'),
        'partial path': (['process', bag, tmp_path / 'x.mcap'], bag,
                         'the partial output of a failed run', ''),
        'params file': (['process', bag, params, '--params-file', params], params,
                        'the output', ''),
        'plot figure': (['plot', bag, '--out', tmp_path], bag, 'the output', ''),
        'animate still': (['animate', bag, '--out', tmp_path], bag, 'the output', ''),
    }[case]
    before, files = {p: _digest(p) for p in tmp_path.iterdir() if p.is_file()}, _files(tmp_path)
    status, out, err = _run(capsys, *args)
    assert status == 2 and out == ''
    assert err == f'softfinger: error: {output}: {what} would overwrite an input{same}: ' \
                  'refusing\n'
    assert {p: _digest(p) for p in tmp_path.iterdir() if p.is_file()} == before
    assert _files(tmp_path) == files                            # no temporary, no partial


def test_a_bag_listed_in_a_rosbag2_directory_is_an_input_too(tmp_path, capsys):
    directory = tmp_path / 'recording'
    directory.mkdir()
    (directory / 'recording_0.mcap').write_bytes(BUNDLED.read_bytes())
    before = _digest(directory / 'recording_0.mcap')
    status, _, err = _run(capsys, 'process', directory, directory / 'recording_0.mcap')
    assert status == 2 and 'would overwrite an input: refusing' in err
    assert _digest(directory / 'recording_0.mcap') == before


# ---- item 8: bounded decompression ---------------------------------------------------------

def _string(text: str) -> bytes:
    return struct.pack('<I', len(text)) + text.encode()


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


HEADER = MAGIC + _record(0x01, _string('ros2') + _string('test'))


def _chunk_bag(path: Path, records: bytes, declared: int, compression: str, data: bytes):
    """Return the chunk's offset in a file of one chunk that declares ``declared`` bytes."""
    body = (struct.pack('<QQQI', 1, 2, declared, zlib.crc32(records)) + _string(compression)
            + struct.pack('<Q', len(data)) + data)
    path.write_bytes(HEADER + _record(0x06, body) + _record(0x0F, struct.pack('<I', 0))
                     + _record(0x02, struct.pack('<QQI', 0, 0, 0)) + MAGIC)
    return len(HEADER)


def _traced_run(capsys, *args):
    tracemalloc.start()
    try:
        status, out, err = _run(capsys, *args)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return status, out, err, peak


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_a_chunk_that_claims_a_gigabyte_is_refused_unread(tmp_path, capsys, compression):
    zeros = bytes(1 << 20)
    data = zstandard.compress(zeros) if compression == 'zstd' else lz4.frame.compress(zeros)
    bag = tmp_path / 'bomb.mcap'
    at = _chunk_bag(bag, zeros, 1 << 30, compression, data)
    for command in ('info', 'process', 'plot', 'animate'):
        extra = {'process': [tmp_path / 'out.mcap'], 'plot': ['--out', tmp_path / 'figures'],
                 'animate': ['--out', tmp_path / 'figures']}.get(command, [])
        status, out, err, peak = _traced_run(capsys, command, bag, *extra)
        assert status == 2, (command, err)
        assert err == (f'softfinger: error: {bag}: chunk at byte {at} declares 1073741824 '
                       'uncompressed bytes, more than the limit of 268435456 bytes '
                       '(--max-chunk-mib)\n'), command
        assert peak < 32 << 20, (command, peak)         # never near the claimed gigabyte
    assert _files(tmp_path) == ['bomb.mcap']


@pytest.mark.parametrize('compression, ratio', [('zstd', 32768), ('lz4', 256), ('', 1)])
def test_a_chunk_that_claims_more_than_its_compression_can_produce_is_refused(
        tmp_path, capsys, compression, ratio):
    records = bytes(4000)
    compress = {'zstd': zstandard.compress, 'lz4': lz4.frame.compress}.get(compression, bytes)
    data = compress(records)
    bag = tmp_path / 'claims.mcap'
    length = 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + len(data)     # the chunk record's body
    declared = ratio * length + 1          # one byte more than the format can give, < 256 MiB
    assert declared < MAX_CHUNK_BYTES
    at = _chunk_bag(bag, records, declared, compression, data)
    status, _, err, peak = _traced_run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 2
    assert err == (f'softfinger: error: {bag}: chunk at byte {at} declares {declared} '
                   f"uncompressed bytes, more than {compression or 'an uncompressed chunk'} can "
                   f'produce from its {length} bytes (corrupted or hostile)\n')
    assert peak < 16 << 20
    # the largest claim the format allows is read, and found to be short: damaged, status 1
    _chunk_bag(bag, records, ratio * length, compression, data)
    status, _, err = _run(capsys, 'info', bag)
    assert status == 1 and f'chunk at byte {at} is corrupted (size or CRC mismatch)' in err


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_a_frame_that_decompresses_to_more_than_its_chunk_declares_is_cut_short(
        tmp_path, capsys, compression):
    records = bytes(1 << 20)
    plenty = bytes(96 << 20)          # its frame does not say how much it holds
    data = (zstandard.ZstdCompressor(write_content_size=False).compress(plenty)
            if compression == 'zstd' else lz4.frame.compress(plenty, store_size=False))
    bag = tmp_path / 'more.mcap'
    at = _chunk_bag(bag, records, len(records), compression, data)
    del plenty
    status, _, err, peak = _traced_run(capsys, 'info', bag)
    assert status == 1
    assert err == (f'softfinger: error: {bag}: chunk at byte {at} is corrupted (size or CRC '
                   'mismatch)\n')
    assert peak < 24 << 20            # at most the declared MiB (and a step) was produced


def test_max_chunk_mib_bounds_real_chunks_and_keeps_what_precedes(tmp_path, capsys):
    bag = tmp_path / 'swing.mcap'
    make_swing_bag(bag, rate_hz=1000, swings=4)       # 1 MiB chunks: each a little more
    with BagReader(bag) as reader:
        inputs = sum(1 for _ in reader.messages())
    status, out, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap', '--max-chunk-mib', '1')
    assert status == 2 and out == '' and err.count('\n') == 1
    assert err.startswith(f'softfinger: error: {bag}: chunk at byte ')
    assert 'more than the limit of 1048576 bytes (--max-chunk-mib)' in err
    assert _files(tmp_path) == ['swing.mcap']          # the first chunk: nothing to keep
    status, out, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap', '--max-chunk-mib', '2')
    assert status == 0 and f'read {inputs} JointState messages' in out
    # a refused chunk after good ones: what precedes it is kept, as for a damaged one
    data = bytearray(bag.read_bytes())
    offsets, pos = [], 8
    while data[pos] != 0x0F:                           # the top-level records up to data end
        opcode, length = struct.unpack_from('<BQ', data, pos)
        if opcode == 0x06:
            offsets.append(pos)
        pos += 9 + length
    assert len(offsets) >= 2
    data[offsets[1] + 9 + 16:offsets[1] + 9 + 24] = struct.pack('<Q', 1 << 30)
    hostile = tmp_path / 'hostile.mcap'
    hostile.write_bytes(bytes(data))
    status, out, err = _run(capsys, 'process', hostile, tmp_path / 'h.mcap')
    assert status == 2
    assert err == (f'softfinger: error: {hostile}: chunk at byte {offsets[1]} declares '
                   '1073741824 uncompressed bytes, more than the limit of 268435456 bytes '
                   '(--max-chunk-mib)\n')
    partial = tmp_path / 'h.partial.mcap'
    assert f'wrote {partial} (the outputs before the error)' in out
    with BagReader(partial) as reader:
        kept = sum(1 for _ in reader.messages({'/fingertip_displacements'}))
    assert 0 < kept < inputs


# ---- item 9: nesting, devices and FIFOs ------------------------------------------------------

NESTED = {'flow sequence': '[' * 5000 + ']' * 5000,
          'flow map': '{a: ' * 5000 + '1' + '}' * 5000,
          'block sequence': ''.join('  ' * i + '-\n' for i in range(2000)),
          'block map': ''.join('  ' * i + 'a:\n' for i in range(2000)) + '  ' * 2000 + '1\n'}


@pytest.mark.parametrize('variant', list(NESTED))
@pytest.mark.parametrize('command', ['info', 'process', 'plot', 'animate'])
def test_a_deeply_nested_metadata_yaml_is_refused_in_one_line(tmp_path, capsys, variant,
                                                              command):
    directory = tmp_path / 'recording'
    directory.mkdir()
    (directory / 'recording_0.mcap').write_bytes(BUNDLED.read_bytes())
    text = NESTED[variant]
    (directory / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  x: ' + text
                                             if variant.startswith('flow') else
                                             'rosbag2_bagfile_information:\n' + text)
    extra = {'process': [tmp_path / 'out.mcap'], 'plot': ['--out', tmp_path / 'figures'],
             'animate': ['--out', tmp_path / 'figures']}.get(command, [])
    status, out, err = _run(capsys, command, directory, *extra)
    assert status == 2 and out == ''
    # a level per line from line 2 (the block map's first key is a sibling of the root's)
    line = {'flow sequence': 2, 'flow map': 2, 'block sequence': 33, 'block map': 34}[variant]
    assert err == (f"softfinger: error: {directory / 'metadata.yaml'}: nested deeper than 32 "
                   f'levels at line {line}\n')
    assert _files(tmp_path) == ['recording']


def _qos_bag(path: Path, offered: str) -> None:
    with open(path, 'wb') as f:
        writer = McapWriter(f)
        schema = writer.register_schema(msg_schemas.FLOAT64, 'ros2msg', msg_schemas.definition(
            msg_schemas.FLOAT64).encode())
        channel = writer.register_channel('/energy', 'cdr', schema,
                                          {'offered_qos_profiles': offered,
                                           'topic_type_hash': ''})
        writer.add_message(channel, 10, cdr.encode_float64(1.0), 10)
        writer.finish()


@pytest.mark.parametrize('variant', list(NESTED))
def test_play_refuses_a_deeply_nested_offered_qos_profiles(tmp_path, variant):
    bag = tmp_path / 'qos.mcap'
    _qos_bag(bag, NESTED[variant])
    done = subprocess.run([SOFTFINGER, 'play', str(bag), '--wait-subscribers', '0', '--settle',
                           '0'], capture_output=True, text=True, timeout=120)
    line = 1 if variant.startswith('flow') else 9
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr == (f'softfinger: error: {bag}: /energy: offered_qos_profiles: nested '
                           f'deeper than 8 levels at line {line}\n')


def _bounded_run(*args) -> subprocess.CompletedProcess:
    """Run the command with 4 GiB of address space, so a regression fails instead of swapping."""
    return subprocess.run([SOFTFINGER, *map(str, args)], capture_output=True, text=True,
                          timeout=120, preexec_fn=_limit_memory)


def test_params_file_that_is_a_device_or_endless_is_refused_unread(tmp_path):
    done = _bounded_run('process', BUNDLED, tmp_path / 'out.mcap', '--params-file', '/dev/zero')
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr == ('softfinger: error: /dev/zero: not a regular file (a character '
                           'device)\n')
    # a regular file that reports no size but holds more than the bound: read up to the bound
    # (8 bytes per page of the address space: terabytes; memory is limited so a regression
    # fails instead of swapping)
    endless = Path('/proc/self/pagemap')
    if endless.exists() and os.access(endless, os.R_OK):
        done = _bounded_run('process', BUNDLED, tmp_path / 'out.mcap', '--params-file', endless)
        assert done.returncode == 2, done.stderr
        assert done.stderr == (f'softfinger: error: {endless}: more than the 1048576 bytes a '
                               'params file may have\n')
    assert _files(tmp_path) == []


def _limit_memory() -> None:
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


@pytest.mark.parametrize('where', ['bag', 'params file', 'bag in a directory'])
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path, where):
    fifo = tmp_path / ('f.yaml' if where == 'params file' else 'f.mcap')
    if where == 'bag in a directory':
        (tmp_path / 'recording').mkdir()
        fifo = tmp_path / 'recording' / 'recording_0.mcap'
    os.mkfifo(fifo)
    target = fifo.parent if where == 'bag in a directory' else fifo
    commands = ([['process', str(BUNDLED), str(tmp_path / 'out.mcap'), '--params-file',
                  str(fifo)]] if where == 'params file' else
                [[command, str(target)] for command in ('info', 'plot', 'animate')]
                + [['process', str(target), str(tmp_path / 'out.mcap')]])
    for args in commands:
        done = subprocess.run([SOFTFINGER, *args], capture_output=True, text=True, timeout=60,
                              cwd=tmp_path)
        kind = 'not a regular file' if where != 'bag' else 'not a regular file or directory'
        assert done.returncode == 2, (args, done.stderr)
        assert done.stderr == f'softfinger: error: {fifo}: {kind} (a FIFO)\n', args
    assert not (tmp_path / 'out.mcap').exists()


# ---- issue 25 section 4: outputs that are not regular files are never replaced -------------

def _special(path: Path, kind: str) -> Path:
    """Make a FIFO, or a character device with /dev/null's numbers (root: os.mknod)."""
    if kind == 'fifo':
        os.mkfifo(path)
    else:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return path


KIND_NAMES = {'fifo': 'a FIFO', 'char device': 'a character device'}


@pytest.mark.parametrize('kind', list(KIND_NAMES))
@pytest.mark.parametrize('command', ['process', 'process partial', 'make-bag', 'plot',
                                     'design-plot', 'record'])
def test_an_output_that_is_not_a_regular_file_is_refused_and_left_alone(
        tmp_path, kind, command):
    if kind == 'char device' and os.geteuid() != 0:
        pytest.skip('os.mknod of a character device needs root')
    out_dir = tmp_path / 'out'
    out_dir.mkdir()
    outputs = tmp_path / 'outputs.mcap'
    if command in ('plot', 'design-plot'):
        assert main(['process', str(BUNDLED), str(outputs)]) == 0
    target = {'process': out_dir / 'out.mcap', 'process partial': out_dir / 'out.partial.mcap',
              'make-bag': out_dir / 'swing.mcap', 'plot': out_dir / 'fig10.png',
              'design-plot': out_dir / 'pareto.png', 'record': out_dir / 'rec.mcap'}[command]
    _special(target, kind)
    if command == 'design-plot':
        assert subprocess.run([SOFTFINGER, 'design', '--vary', 'young_modulus=2e5:3e5:2',
                               '--workers', '1', '--out', str(tmp_path / 'sweep')],
                              capture_output=True, timeout=300).returncode == 0
    args = {'process': ['process', BUNDLED, out_dir / 'out.mcap'],
            'process partial': ['process', BUNDLED, out_dir / 'out.mcap'],
            'make-bag': ['make-bag', target], 'plot': ['plot', outputs, '--out', out_dir],
            'design-plot': ['design-plot', tmp_path / 'sweep', '--pareto', 'max_grasp_force',
                            'peak_joint_torque', '--out', target],
            'record': ['record', target, '--topics', '/nothing', '--discovery-timeout', '0',
                       '--duration', '0']}[command]
    done = subprocess.run([SOFTFINGER, *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines()[-1:] == [
        f'softfinger: error: {target}: not a regular file ({KIND_NAMES[kind]}): refusing to '
        'write it']
    assert done.stderr.count('softfinger: error') == 1
    mode = os.lstat(target).st_mode         # still the node it was: not renamed over
    assert (stat.S_ISFIFO(mode) if kind == 'fifo' else
            stat.S_ISCHR(mode) and os.lstat(target).st_rdev == os.makedev(1, 3))
    assert _files(out_dir) == [target.name]     # and no temporary left beside it


# ---- issue 25 section 4: a params file is bounded by its element count before it is parsed --

def test_a_params_file_of_100000_values_is_refused_within_two_seconds(tmp_path):
    params = tmp_path / 'params.yaml'       # under 1 MiB: only the element count refuses it
    params.write_text('/**:\n  ros__parameters:\n    hardware_id: ['
                      + ', '.join(['0'] * 100_000) + ']\n')
    assert params.stat().st_size < 1 << 20
    done, seconds = cpu_seconds_of(lambda: _bounded_run('process', BUNDLED, tmp_path / 'out.mcap',
                                                        '--params-file', params))
    # the command's start-up (imports) is part of it; the bound itself costs a fraction (CPU
    # seconds: on a loaded machine the wall time stretches by the waits for a core)
    assert seconds < 2.0 + _startup_seconds()
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr == (f'softfinger: error: {params}: more than the 10000 elements (values, '
                           'maps and lists) it may have, at line 3\n')
    assert _files(tmp_path) == ['params.yaml']


def _startup_seconds() -> float:
    """Return the CPU seconds of a refusal at once (a missing bag): the command's start-up."""
    return cpu_seconds_of(lambda: subprocess.run(
        [SOFTFINGER, 'process', '/nonexistent.mcap', '/tmp/x.mcap'], capture_output=True,
        timeout=120))[1]


# ---- item 10: every message a user sees is bounded ------------------------------------------

def test_a_params_file_with_a_long_list_gives_a_short_line(tmp_path, capsys):
    params = tmp_path / 'params.yaml'       # within the element bound: the value is refused
    params.write_text('/**:\n  ros__parameters:\n    hardware_id: ['
                      + ', '.join(['0'] * 5_000) + ']\n')
    status, out, err = _run(capsys, 'process', BUNDLED, tmp_path / 'out.mcap', '--params-file',
                            params)
    assert status == 1 and err.count('\n') == 1
    assert err.startswith(f'softfinger: error: {params}: hardware_id must be a string, got [0, ')
    assert len(err) < 400 and err.rstrip().endswith('more characters cut]')


def test_names_of_any_length_give_bounded_lines(tmp_path, capsys):
    long_topic, long_type = '/t' + 'x' * 100_000, 'p/msg/' + 'Y' * 100_000
    bag = tmp_path / 'long.mcap'
    with open(bag, 'wb') as f:
        writer = McapWriter(f)
        schema = writer.register_schema(long_type, 'ros2msg', b'float64 data\n')
        for topic in (long_topic, '/joint_states'):
            channel = writer.register_channel(topic, 'cdr', schema, {})
            writer.add_message(channel, 10, cdr.encode_float64(1.0), 10)
        writer.finish()
    status, out, err = _run(capsys, 'info', bag)
    assert status == 0 and max(map(len, out.splitlines())) < 700
    assert 'more characters cut]' in out
    status, out, err = _run(capsys, 'process', bag, tmp_path / 'out.mcap')
    assert status == 1 and err.count('\n') == 1 and len(err) < MESSAGE_LIMIT + 80
    assert err.startswith(f"softfinger: error: {bag}: unknown schema 'p/msg/YYYY")
