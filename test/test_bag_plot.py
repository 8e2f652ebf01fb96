# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plot: the series it reads from an outputs bag, and the PNGs it writes."""
from pathlib import Path

import numpy as np
import pytest
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.io import cdr
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.tools.cli import main
from softfinger_ros.tools.plot import read_series
from softfinger_ros.tools.process import process_bag


BUNDLED = Path(__file__).resolve().parents[1] / 'bags' / 'swing_sequence.mcap'


@pytest.fixture(scope='module')
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp('plot') / 'outputs.mcap'
    process_bag(BUNDLED, out)
    return out


def test_series_are_the_solver_values_at_their_stamps(outputs):
    series = read_series(outputs)
    seq = swing_sequence()
    solver = QuasiStaticSolver(paper_gripper())
    states = [solver.solve(r, l) for r, l in zip(seq.theta_r.tolist(), seq.theta_l.tolist())]
    ok = np.array([s.status is GraspStatus.OK for s in states])
    t_theta, theta = series['theta_obj']
    np.testing.assert_allclose(t_theta, seq.t[ok], atol=1e-9)
    np.testing.assert_allclose(theta, [s.theta_obj for s in states if s.status is GraspStatus.OK],
                               atol=1e-15)
    for name, attr in (('d_r', 'd_r'), ('d_l', 'd_l'), ('U', 'energy')):
        t, values = series[name]
        np.testing.assert_allclose(t, seq.t, atol=1e-9)
        np.testing.assert_array_equal(values, [getattr(s, attr) for s in states])
    with BagReader(outputs) as reader:        # I_f: from every /diagnostics that reports it
        reported = [kv.value for m in reader.messages({'/diagnostics'})
                    for s in cdr.decode_diagnostic_array(m.data).status for kv in s.values
                    if 'I_f' in kv.key]
    assert list(series['I_f'][1]) == [float(v) for v in reported]


def test_plot_writes_two_pngs(outputs, tmp_path, capsys):
    assert main(['plot', str(outputs), '--out', str(tmp_path)]) == 0
    for name in ('fig10.png', 'timeseries.png'):
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b'\x89PNG\r\n\x1a\n') and len(data) > 20_000
    assert 'fig10.png' in capsys.readouterr().out


def test_plot_of_an_input_bag_is_a_clear_error(tmp_path, capsys):
    assert main(['plot', str(BUNDLED), '--out', str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert str(BUNDLED) in err and 'not an outputs bag' in err


def test_i_f_is_placed_at_the_evaluated_state_stamp_not_the_diagnostics_header(outputs, tmp_path):
    """A live stability node stamps /diagnostics with its own (wall) clock; the plot must not."""
    from softfinger_ros.io.bag_writer import BagWriter

    shifted = tmp_path / 'wall_clock_diagnostics.mcap'
    with BagReader(outputs) as reader, BagWriter(shifted) as writer:
        for msg in reader.messages(check_order=False):
            topic, data = msg.channel.topic, msg.data
            if not writer.has_topic(topic):
                writer.add_topic(topic, msg.channel.type_name)
            if topic == '/diagnostics':
                diag = cdr.decode_diagnostic_array(data)
                stamp = diag.header.stamp._replace(sec=diag.header.stamp.sec + 100_000)
                diag = diag._replace(header=diag.header._replace(stamp=stamp))
                data = cdr.encode_diagnostic_array(diag)
            writer.write(topic, data, msg.log_time)
    expected, moved = read_series(outputs)['I_f'], read_series(shifted)['I_f']
    assert len(expected[0]) > 3
    np.testing.assert_array_equal(moved[0], expected[0])
    np.testing.assert_array_equal(moved[1], expected[1])
    assert moved[0].max() < 20.0   # seconds since the first stamp, as the other series


def test_plot_of_a_garbled_message_names_the_file(tmp_path, capsys):
    from softfinger_ros.io import msg_schemas
    from softfinger_ros.io.bag_writer import BagWriter

    bag = tmp_path / 'garbled.mcap'
    with BagWriter(bag) as writer:      # the solver's set of topics, one message garbled
        writer.add_topic('/fingertip_displacements', msg_schemas.JOINT_STATE)
        writer.add_topic('/potential_energy', msg_schemas.FLOAT64)
        writer.write('/potential_energy', b'\x00\x01\x00\x00\x01', 1)
    assert main(['plot', str(bag), '--out', str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and str(bag) in err and 'malformed std_msgs/msg/Float64' in err


def _with_a_chunk_twice(path, copy_path, chunk=1):
    """Copy the bag at ``path`` with its ``chunk``-th chunk record written twice in a row."""
    import struct
    data, pos, chunks = path.read_bytes(), 8, []
    while data[pos] != 0x0F:                       # top-level records up to the data end
        opcode, length = struct.unpack_from('<BQ', data, pos)
        if opcode == 0x06:
            chunks.append((pos, pos + 9 + length))
        pos += 9 + length
    start, end = chunks[chunk]
    copy_path.write_bytes(data[:end] + data[start:end] + data[end:])
    return len(chunks)


def test_a_chunk_written_twice_is_plotted_in_stamp_order_with_a_warning(tmp_path, capsys):
    from softfinger_ros.tools.make_bag import make_swing_bag
    from softfinger_ros.tools.plot import in_stamp_order
    bag, outputs = tmp_path / 'swing.mcap', tmp_path / 'outputs.mcap'
    make_swing_bag(bag, rate_hz=1000, swings=1)
    process_bag(bag, outputs)
    doubled = tmp_path / 'doubled.mcap'
    assert _with_a_chunk_twice(outputs, doubled) >= 3
    assert main(['plot', str(doubled), '--out', str(tmp_path / 'figures')]) == 0
    captured = capsys.readouterr()
    assert captured.err.count('\n') == 1
    assert captured.err.startswith(f'softfinger plot: warning: {doubled}: the stamps of ')
    assert 'go back in time (e.g. a chunk written twice): drawn in stamp order, ' in captured.err
    original, read = read_series(outputs), read_series(doubled)
    assert any((np.diff(t) < 0).any() for t, _ in read.values())       # as read: back in time
    drawn, warning = in_stamp_order(read, doubled)
    assert warning and warning in captured.err
    for name, (t, v) in original.items():       # what is drawn: the bag without the copy
        np.testing.assert_array_equal(drawn[name][0], t)
        np.testing.assert_array_equal(drawn[name][1], v)
    assert in_stamp_order(original, outputs)[1] == ''


def _line_columns(png: Path) -> np.ndarray:
    """Return the x pixel columns of timeseries.png that hold the lines' colour (C0)."""
    from PIL import Image

    pixels = np.asarray(Image.open(png).convert('RGB')).astype(int)
    c0 = np.array([0x1f, 0x77, 0xb4])
    return np.flatnonzero((np.abs(pixels - c0).sum(axis=2) < 40).any(axis=0))


def test_plot_breaks_its_lines_where_the_data_stop(tmp_path, capsys):
    """5 s of the swing, 56 s with the driver off, 5 s more: no line drawn across the 56 s."""
    from softfinger_ros.io import msg_schemas
    from softfinger_ros.io.bag_writer import BagWriter

    seq = swing_sequence(rate_hz=100.0, swings=3)
    k = len(seq.t) // 4
    bag = tmp_path / 'gap.mcap'
    start = 1_765_000_000 * 10**9
    with BagWriter(bag) as writer:
        writer.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i in range(1000):
            j = k + i % 500
            stamp = start + i * 10_000_000 + (56 * 10**9 if i >= 500 else 0)
            writer.write('/joint_states', cdr.joint_state_bytes(
                *divmod(stamp, 10**9), '', ('right_finger_joint', 'left_finger_joint'),
                (float(seq.theta_r[j]), float(seq.theta_l[j]))), stamp)
    assert main(['process', str(bag), str(tmp_path / 'out.mcap')]) == 0
    assert main(['plot', str(tmp_path / 'out.mcap'), '--out', str(tmp_path)]) == 0
    columns = _line_columns(tmp_path / 'timeseries.png')
    span = columns[-1] - columns[0]
    holes = np.diff(columns)
    # the 56 s of 66 s: one run of columns without a line, most of the width
    assert holes.max() > 0.75 * span, (holes.max(), span)
    assert np.count_nonzero(holes > 0.05 * span) == 1
