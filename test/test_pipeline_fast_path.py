# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The shortcuts of solver_node's per-message path give what the full checks give.

The shortcuts: the finger-joint indices remembered for a repeated names tuple, the one-sum finite
guard, the int()/float()/isinstance class tests and the solver's clamps written without builtins.
"""
import math

import numpy as np
import pytest
from softfinger_ros.core.gripper import GraspState, GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.logic.solver_pipeline import (_finite_outputs, InputCase, InputError,
                                                  JointMapping, SolverPipeline)


R, L = 'right_finger_joint', 'left_finger_joint'


def _decoded(names, positions, stamp=(1, 0)):
    """
    Return the message as solver_node's serialized path sees it.

    A known layout decodes to the same names tuple.
    """
    return cdr.decode_joint_state(cdr.joint_state_bytes(*stamp, '', tuple(names),
                                                        tuple(positions)))


def _case(mapping, msg):
    try:
        return mapping.angles(msg)
    except InputError as error:
        return error.case


def test_remembered_names_never_give_another_messages_indices_or_skip_a_check():
    mapping = JointMapping(right_sign=-1, left_offset=0.05)
    first = _decoded((R, L), (0.1, 0.2))
    again = _decoded((R, L), (0.3, 0.4))
    assert again.name is first.name                      # the case the shortcut is for
    assert mapping.angles(first) == pytest.approx((-0.1, 0.15))
    assert mapping.angles(again) == pytest.approx((-0.3, 0.35))
    # the same names in the other order, then longer, then each malformed shape after a good one
    sequence = [((L, R), (0.1, 0.2), (-0.2, 0.05)),
                (('arm', R, L), (9.0, 0.1, 0.2), (-0.1, 0.15)),
                ((R, L), (0.1, 0.2, 0.3), InputCase.LENGTH_MISMATCH),
                ((R, L, R), (0.1, 0.2, 0.3), InputCase.DUPLICATE_JOINT),
                ((R, L), (0.1, 0.2), (-0.1, 0.15)),
                ((R, 'x'), (0.1, 0.2), InputCase.MISSING_JOINT),
                (('a', 'b'), (0.1, 0.2), InputCase.OTHER_JOINTS),
                ((R, L), (math.nan, 0.2), InputCase.NON_FINITE),
                ((R, L), (0.1, 2.0), InputCase.ANGLE_OUT_OF_RANGE),
                ((L, R), (0.1, 0.2), (-0.2, 0.05))]
    for names, positions, expected in sequence:
        for msg in (_decoded(names, positions), _decoded(names, positions),
                    cdr.JointState(first.header, list(names), list(positions), (), ())):
            got = _case(mapping, msg)
            if isinstance(expected, InputCase):
                assert got is expected, (names, positions, msg)
            else:
                assert got == pytest.approx(expected), (names, positions, msg)
    # a lengths mismatch of the remembered names is still told before anything else
    assert _case(mapping, cdr.JointState(first.header, (L, R), (0.1,), (), ())) \
        is InputCase.LENGTH_MISMATCH


def test_positions_of_other_number_types_are_converted_as_float_does():
    mapping = JointMapping()
    header = _decoded((R, L), (0.0, 0.0)).header
    for positions in ((1, 0), (np.float32(0.25), np.int64(0)), (True, 0.5)):
        theta = mapping.angles(cdr.JointState(header, (R, L), positions, (), ()))
        assert theta == (float(positions[0]), float(positions[1]))
        assert all(type(t) is float for t in theta)


def _state(**values):
    base = {'theta_r': 0.1, 'theta_l': 0.1, 'status': GraspStatus.OK, 'theta_obj': 0.0,
            'd_r': 1e-3, 'd_l': 1e-3, 'energy': 1e-3, 'force_r': 1.0, 'force_l': 1.0, 'x': 0.03,
            'y': 0.1}
    return GraspState(**{**base, **values})


@pytest.mark.parametrize('values, finite', [
    ({}, True),
    ({'x': 1.7e308, 'y': 1.7e308}, True),           # the sum overflows, every term is finite
    ({'energy': -1.7e308, 'force_r': -1.7e308}, True),
    ({'x': math.inf}, False), ({'y': -math.inf}, False), ({'energy': math.nan}, False),
    ({'x': math.inf, 'y': -math.inf}, False),       # the sum is NaN
    ({'theta_obj': math.nan}, False), ({'d_r': math.inf}, False), ({'d_l': math.nan}, False),
    ({'force_r': math.inf}, False), ({'force_l': -math.inf}, False)])
def test_finite_guard_is_the_term_by_term_check(values, finite):
    state = _state(**values)
    assert _finite_outputs(state) is finite
    assert finite == all(math.isfinite(v) for v in (state.x, state.y, state.theta_obj, state.d_r,
                                                    state.d_l, state.energy, state.force_r,
                                                    state.force_l))


def test_stamps_of_other_integer_types_count_as_stamp_to_ns_does():
    pipeline = SolverPipeline(paper_gripper())
    good = _decoded((R, L), (0.14, 0.14))
    for sec, nanosec in ((5, 7), (np.int64(6), np.uint32(8)), (np.int16(7), True)):
        stamp = cdr.Time(sec, nanosec)
        msg = good._replace(header=cdr.Header(stamp, ''))
        result = pipeline.handle(msg)
        assert result.stamp_ns == stamp_to_ns(stamp) and type(result.stamp_ns) is int
        assert result.case is InputCase.OK and not result.restarted


def test_solver_takes_the_same_numbers_and_refuses_the_same_inputs():
    gripper = paper_gripper()
    reference = QuasiStaticSolver(gripper).solve(0.14, 0.12)
    for theta_r, theta_l in ((np.float64(0.14), 0.12), (0.14, np.float64(0.12))):
        assert QuasiStaticSolver(gripper).solve(theta_r, theta_l) == reference
    assert QuasiStaticSolver(gripper).solve(0, 0).status is GraspStatus.NO_CONTACT
    for bad in (None, '0.1', math.nan, math.inf, np.float32(0.1), 1j):
        with pytest.raises((ValueError, TypeError)):
            QuasiStaticSolver(gripper).solve(bad, 0.1)
        with pytest.raises((ValueError, TypeError)):
            QuasiStaticSolver(gripper).solve(0.1, bad)
