# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger fit`` on recordings made without the fit's model: the 95 % intervals are honest.

The recordings share no code with the fit's predictions (``predict_path``, ``settle_path``,
``minimum_joint_torques``): each sample's equilibrium is a direct 2-D minimisation of eq. 27 over
(d_r, theta_obj) (Nelder-Mead, warm-started from the previous sample, as test_gripper's
``direct_minimum``), and the joint torques are central differences of eq. 27 with the object held
where that minimum puts it (virtual work, test_joint_statics' ``_held_energy``). The driver
reports them as efforts in N m (offsets +-1.5 deg, the left joint mirrored), with Gaussian noise
of 0.01 N m. Over 20 noise seeds, +-1.96 standard errors must cover the truth at least 17 times
for each fitted parameter (a binomial 95 % coverage gives 17 or more with probability 0.98).
"""
import math
from pathlib import Path
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import optimize
from softfinger_ros import contract
from softfinger_ros.core.calibration import CalibrationParameters
from softfinger_ros.core.paper_parameters import (DEFAULT_FINGER_SPACING, DEFAULT_OBJECT_WIDTH,
                                                  PAPER_FINGER_LENGTH, PAPER_FINGERTIP_RADIUS,
                                                  PAPER_YOUNG_MODULUS)
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from test_calibration_commands import estimates
from test_gripper import eq27_energy
from test_joint_statics import _held_energy


BIN = Path(sys.executable).parent
R = math.radians
TRUTH = CalibrationParameters(
    young_modulus=0.6 * PAPER_YOUNG_MODULUS, fingertip_radius=PAPER_FINGERTIP_RADIUS,
    finger_length=PAPER_FINGER_LENGTH + 0.001, finger_spacing=DEFAULT_FINGER_SPACING,
    object_width=DEFAULT_OBJECT_WIDTH - 0.002, right_offset=R(1.5), left_offset=R(-1.5),
    left_sign=-1)
FITTED = ('young_modulus', 'object_width', 'right_offset', 'left_offset')
EFFORT_NOISE = 0.01          # [N m]
SEEDS = 20
RATE_HZ = 100.0


def _minimum(gripper, theta_r, theta_l, guess):
    """
    Return (d_r, theta_obj) minimising eq. 27 over both, from ``guess`` (mm, rad).

    Converged when the simplex is within 1e-10 (mm, rad) and its energies within 1e-12 mJ. A
    tighter ``fatol`` is below the resolution of energies of ~200 mJ (one ulp is 3e-14 mJ): it
    asks for equal values, which some samples never reach, running to ``maxiter`` unconverged.
    """
    result = optimize.minimize(eq27_energy(gripper, theta_r, theta_l), guess, method='Nelder-Mead',
                               options={'xatol': 1e-10, 'fatol': 1e-12, 'maxiter': 20000})
    assert result.success, result.message
    return result.x


def _true_torques():
    """Return the swing's model angles and the true joint torques (0 with open fingers)."""
    gripper = TRUTH.gripper()
    seq = swing_sequence(rate_hz=RATE_HZ, swings=1)
    torques = np.zeros((len(seq), 2))
    guess = None
    h = 1e-6
    for i, (theta_r, theta_l) in enumerate(zip(seq.theta_r.tolist(), seq.theta_l.tolist())):
        if gripper.total_displacement(0.0, theta_r, theta_l) <= 0.0:
            guess = None                # open fingers: nothing held, no torque
            continue
        if guess is None:
            guess = [0.5e3 * gripper.total_displacement(0.0, theta_r, theta_l), 0.0]
        guess = _minimum(gripper, theta_r, theta_l, guess)
        d_r, theta = guess[0] * 1e-3, guess[1]
        d_l = gripper.total_displacement(theta, theta_r, theta_l) - d_r
        state = SimpleNamespace(theta_r=theta_r, theta_l=theta_l, theta_obj=theta, d_r=d_r,
                                d_l=d_l)
        torques[i] = [(_held_energy(gripper, state, theta_r + dr, theta_l + dl)
                       - _held_energy(gripper, state, theta_r - dr, theta_l - dl)) / (2 * h)
                      for dr, dl in ((h, 0.0), (0.0, h))]
    return seq, torques


def _write(path, seq, torques, seed):
    """Write the driver's JointStates: positions offset + sign * theta, noisy efforts."""
    rng = np.random.default_rng(seed)
    right = TRUTH.right_offset + TRUTH.right_sign * seq.theta_r
    left = TRUTH.left_offset + TRUTH.left_sign * seq.theta_l
    efforts = torques * np.array([TRUTH.right_sign, TRUTH.left_sign])
    efforts = efforts + rng.normal(0.0, EFFORT_NOISE, efforts.shape)
    names = (contract.RIGHT_JOINT, contract.LEFT_JOINT)
    with BagWriter(path) as bag:
        bag.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for i, t in enumerate(seq.t.tolist()):
            stamp = 1_765_000_000 * 10**9 + round(t * 1e9)
            header = cdr.Header(cdr.Time(*divmod(stamp, 1_000_000_000)), '')
            bag.write('/joint_states', cdr.encode_joint_state(cdr.JointState(
                header, names, (float(right[i]), float(left[i])), (),
                (float(efforts[i, 0]), float(efforts[i, 1])))), stamp)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """Return the fit of every seed's recording through the command line."""
    tmp = tmp_path_factory.mktemp('independent')
    seq, torques = _true_torques()
    assert np.abs(torques).max() > 1.0           # the grasp holds N m, not noise
    params = tmp / 'start.yaml'                  # the lengths held at the truth
    params.write_text('/**:\n  ros__parameters:\n'
                      f'    finger_length: {TRUTH.finger_length!r}\n'
                      f'    finger_spacing: {TRUTH.finger_spacing!r}\n    left_sign: -1\n')
    out = []
    for seed in range(SEEDS):
        bag = tmp / f'seed{seed}.mcap'
        _write(bag, seq, torques, seed)
        run = subprocess.run([str(BIN / 'softfinger'), 'fit', str(bag), '--fit',
                              ','.join(FITTED), '--effort', '--params-file', str(params)],
                             capture_output=True, text=True, timeout=240)
        assert run.returncode == 0, run.stderr[-2000:]
        out.append(estimates(run.stdout))
    return out


@pytest.mark.parametrize('name', FITTED)
def test_95_percent_intervals_cover_the_truth_of_an_independent_recording(runs, name):
    covered = [abs(found[name][0] - TRUTH.value(name)) <= 1.96 * found[name][1]
               for found in runs]
    assert sum(covered) >= 17, [(found[name], TRUTH.value(name)) for found in runs]
    # and the errors are small: the intervals are not wide to cover anything
    spread = np.std([found[name][0] for found in runs])
    typical = np.median([found[name][1] for found in runs])
    assert 0.5 < spread / typical < 1.6, (spread, typical)
