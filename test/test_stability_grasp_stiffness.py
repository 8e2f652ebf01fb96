# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The live grasp stiffness is the Hessian of the grasp's total potential (eq. 27, issue 11.1).

Checked against finite differences of the package's own eq. 27 (``TwoFingerGripper.total_energy``)
and of a 9-coordinate potential written out below from the rigid-body kinematics (the face as a
plane through the displaced object's faces, the fingertip centres as displaced points), against
the solver's reduced rotational stiffness, and against entries derived by hand.
"""
import math

import numpy as np
import pytest
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import QuasiStaticSolver, TwoFingerGripper
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.stability.contact_stiffness import FingerStiffness
from softfinger_ros.core.stability.grasp_stiffness import (CUTKOSKY_PAD_SHEAR_RATIO,
                                                           live_grasp_stiffness)


CLOSE, SWING = math.radians(8.0), math.radians(20.0)
RIGID = FingerStiffness(math.inf, math.inf, math.inf)


def swing_states():
    """
    Return the phase-1 end, then phase 2 and phase 3, tracked by one solver.

    The phases are those of docs/model.md, "The swing sequence".
    """
    gripper = paper_gripper()
    solver = QuasiStaticSolver(gripper)
    for s in np.linspace(0.05, 1.0, 20):
        state = solver.solve(CLOSE * s, CLOSE * s)
    states = [state]
    for s in np.linspace(0.0, 1.0, 21)[1:]:
        states.append(solver.solve(CLOSE + SWING * s, CLOSE - SWING * s))
    for s in np.linspace(1.0, -1.0, 21)[1:]:
        states.append(solver.solve(CLOSE + SWING * s, CLOSE - SWING * s))
    return [(gripper, st) for st in states[::4] if st.valid]


def random_states(count=12, seed=11):
    """Random grippers (radius, modulus, lengths, widths) and random closing finger angles."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        a, width = rng.uniform(0.01, 0.03), rng.uniform(0.01, 0.06)
        gripper = TwoFingerGripper(HemisphericalFingertip(a, rng.uniform(1e5, 2e6)),
                                   finger_length=rng.uniform(0.03, 0.1),
                                   finger_spacing=width + 2 * a, object_width=width)
        solver = QuasiStaticSolver(gripper)
        close, swing = rng.uniform(0.02, 0.2), rng.uniform(-0.3, 0.3)
        for s in np.linspace(0.1, 1.0, 10):
            state = solver.solve(close * s, close * s)
        for s in np.linspace(0.1, 1.0, 10):
            state = solver.solve(close + swing * s, close - swing * s)
        if state.valid:
            cases.append((gripper, state))
    return cases


CASES = swing_states() + random_states()


def frame(gripper, state):
    """N, t, the object's centre P and the fingertip centres at the minimum."""
    a, w = gripper.fingertip.radius, gripper.object_width
    n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj)])
    t = np.array([-n[1], n[0]])
    o_r, o_l = gripper.fingertip_centres(state.theta_r, state.theta_l)
    return n, t, o_l + (a - state.d_l + 0.5 * w) * n, o_l, o_r


def fd_hessian(fun, size, steps):
    hessian = np.zeros((size, size))
    e = np.diag(steps)
    for i in range(size):
        for j in range(size):
            hessian[i, j] = (fun(e[i] + e[j]) - fun(e[i] - e[j]) - fun(-e[i] + e[j])
                             + fun(-e[i] - e[j])) / (4 * steps[i] * steps[j])
    return hessian


def eq27_of_object_displacement(gripper, state):
    """Eq. 27 (``total_energy``) as a function of (x along n, gamma about the object's centre)."""
    a, w = gripper.fingertip.radius, gripper.object_width
    n0, t0, centre, _, o_r = frame(gripper, state)

    def energy(q):
        x, gamma = q
        n = math.cos(gamma) * n0 + math.sin(gamma) * t0
        d_r = a + 0.5 * w - n @ (o_r - centre - x * n0)     # right face is W/2 beyond the centre
        return gripper.total_energy(d_r, state.theta_obj + gamma, state.theta_r, state.theta_l)
    return energy


def full_potential(gripper, state, finger, ratio):
    """V(x, y, gamma, u_l, v_l, alpha_l, u_r, v_r, alpha_r) from rigid-body kinematics."""
    tip, w = gripper.fingertip, gripper.object_width
    a = tip.radius
    n0, t0, centre, o_l, o_r = frame(gripper, state)
    k_t = [ratio * tip.energy_second_derivatives(d, phi)[0]
           for d, phi in ((state.d_l, state.theta_obj + state.theta_l),
                          (state.d_r, state.theta_obj - state.theta_r))]
    contacts = [o_l + (a - state.d_l) * n0, o_r - (a - state.d_r) * n0]

    def rot(angle, v):
        c, s = math.cos(angle), math.sin(angle)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

    def potential(q):
        x, y, gamma = q[:3]
        moved_centre = centre + x * n0 + y * t0
        n = rot(gamma, n0)
        t = rot(gamma, t0)
        value = 0.0
        for side, (o, contact, dofs, k) in enumerate(zip((o_l, o_r), contacts, (q[3:6], q[6:9]),
                                                         k_t)):
            u, v, alpha = dofs
            o_moved = o + u * n0 + v * t0
            face_point = moved_centre + (-0.5 if side == 0 else 0.5) * w * n
            gap = (face_point - o_moved) @ n            # centre-to-face distance along n
            d = a - (gap if side == 0 else -gap)
            phi = (state.theta_obj + state.theta_l if side == 0
                   else state.theta_obj - state.theta_r) + gamma - alpha
            value += float(tip.energy(d, phi))
            object_point = moved_centre + rot(gamma, contact - centre)   # material points
            tip_point = o_moved + rot(alpha, contact - o)
            value += 0.5 * k * float((object_point - tip_point) @ t) ** 2
            for stiffness, coordinate in zip((finger.k_a, finger.k_b, finger.k_alpha), dofs):
                if math.isfinite(stiffness):
                    value += 0.5 * stiffness * coordinate ** 2
        return value
    return potential


@pytest.mark.parametrize('gripper, state', CASES)
def test_energy_block_is_the_finite_difference_hessian_of_eq_27(gripper, state):
    block = live_grasp_stiffness(gripper, state).energy_block
    a = gripper.fingertip.radius
    exact = fd_hessian(eq27_of_object_displacement(gripper, state), 2, [1e-3 * a, 1e-3])
    np.testing.assert_allclose(block, exact, rtol=1e-4, atol=1e-4 * np.abs(exact).max() * 1e-3)
    assert block[0, 1] == pytest.approx(exact[0, 1], rel=1e-4, abs=1e-6 * abs(exact[0, 0]) * a)


@pytest.mark.parametrize('gripper, state', CASES)
def test_energy_block_schur_complement_is_the_solvers_rotational_stiffness(gripper, state):
    b = live_grasp_stiffness(gripper, state).energy_block
    assert b[1, 1] - b[0, 1] ** 2 / b[0, 0] == pytest.approx(state.rotational_stiffness, rel=1e-9)


@pytest.mark.parametrize('finger', [RIGID, FingerStiffness(3e4, 2e4, 5.0),
                                    FingerStiffness(math.inf, 8e3, 0.5),
                                    FingerStiffness(1e4, math.inf, math.inf)])
@pytest.mark.parametrize('gripper, state', CASES[::3])
def test_full_hessian_is_the_finite_difference_hessian_of_the_written_out_potential(
        gripper, state, finger):
    result = live_grasp_stiffness(gripper, state, finger, CUTKOSKY_PAD_SHEAR_RATIO)
    free = [i for i in range(9) if i < 3 or math.isfinite(
        (finger.k_a, finger.k_b, finger.k_alpha)[(i - 3) % 3])]
    potential = full_potential(gripper, state, finger, CUTKOSKY_PAD_SHEAR_RATIO)

    def restricted(q_free):
        q = np.zeros(9)
        q[free] = q_free
        return potential(q)
    a = gripper.fingertip.radius
    steps = [1e-3 * a if i % 3 != 2 else 1e-3 for i in free]
    exact = fd_hessian(restricted, len(free), steps)
    scale = np.sqrt(np.outer(np.abs(np.diag(exact)), np.abs(np.diag(exact))))
    assert np.all(np.abs(result.hessian - exact) <= 1e-4 * scale + 1e-9)
    assert result.stable == bool(np.linalg.eigvalsh(exact)[0] > 0)


@pytest.mark.parametrize('gripper, state', CASES)
def test_tangential_model_alone_gives_k_yy(gripper, state):
    """
    Rigid fingers: K_yy = k_t,r + k_t,l, K_y gamma = (k_t,r - k_t,l) W / 2.

    With ratio 0 the energy model gives K_yy = K_xy = K_y gamma = 0 (y moves the face along
    itself).
    """
    result = live_grasp_stiffness(gripper, state)
    k_r, k_l = result.tangential_stiffness
    tip = gripper.fingertip
    assert k_r == pytest.approx(tip.energy_second_derivatives(state.d_r, state.theta_obj
                                                              - state.theta_r)[0] / 3, rel=1e-12)
    w = gripper.object_width
    k = result.matrix
    assert k[1, 1] == pytest.approx(k_r + k_l, rel=1e-12)
    assert k[1, 2] == pytest.approx((k_r - k_l) * w / 2, rel=1e-6, abs=1e-9 * k[1, 1] * w)
    assert k[2, 2] - result.energy_block[1, 1] == pytest.approx((k_r + k_l) * w * w / 4, rel=1e-9)
    bare = live_grasp_stiffness(gripper, state, RIGID, 0.0).matrix
    assert bare[1, 1] == 0.0 and abs(bare[0, 1]) < 1e-12 * bare[0, 0]
    assert abs(bare[1, 2]) <= 1e-9 * abs(state.force_r)          # F_r - F_l at balance
    np.testing.assert_allclose(bare[np.ix_((0, 2), (0, 2))], result.energy_block, rtol=1e-12)


def test_symmetric_phase_one_end_by_hand():
    """
    theta_r = theta_l = 8 deg, theta_obj = 0, tau = 0: the symmetric phase-1 end by hand.

    With U = pi E d^3 / (3 cos^2 phi), K_xx = 2 U_dd, K_x gamma = -2 U_dphi (the tilts are
    +-8 deg, U_dphi is odd), and K_gamma gamma = 2 (U_phiphi + F (a - d + W/2)): the preload term
    is stabilising with lever a - d + W/2 (the face rotates about the object's centre on a
    fingertip whose centre is fixed), not Cutkosky's glued-pad -F W. The issue's numbers:
    3.23 N m/rad, Schur complement 3.20.
    """
    gripper, state = CASES[0]
    assert state.theta_obj == pytest.approx(0.0, abs=1e-12)
    block = live_grasp_stiffness(gripper, state).energy_block
    E, a, w = gripper.fingertip.young_modulus, gripper.fingertip.radius, gripper.object_width
    d, phi, f = state.d_l, CLOSE, state.force_l
    c2 = math.cos(phi) ** 2
    u_dd = 2 * math.pi * E * d / c2
    u_dphi = 2 * math.pi * E * d * d * math.tan(phi) / c2
    u_phiphi = 2 * math.pi * E * d ** 3 / 3 / c2 * (2 * math.tan(phi) ** 2 + 1 / c2)
    assert f == pytest.approx(math.pi * E * d * d / c2, rel=1e-12)
    assert block[0, 0] == pytest.approx(2 * u_dd, rel=1e-12)
    assert block[0, 1] == pytest.approx(-2 * u_dphi, rel=1e-9)
    assert block[1, 1] == pytest.approx(2 * (u_phiphi + f * (a - d + w / 2)), rel=1e-9)
    assert block[1, 1] == pytest.approx(3.23, abs=0.005)
    assert state.rotational_stiffness == pytest.approx(3.20, abs=0.01)


def test_finger_stiffness_in_series_only_softens_and_lateral_compliance_destabilises():
    """
    Springs in series lower K; a laterally compliant finger (k_b) destabilises.

    A laterally compliant finger lets the preload's +-F v_i gamma term turn the object: unstable
    below some k_b (Cutkosky Sec. 5.1's instability).
    """
    gripper, state = CASES[0]
    rigid = live_grasp_stiffness(gripper, state).matrix
    for finger in (FingerStiffness(1e4, 1e4, 1.0), FingerStiffness(3e3, math.inf, math.inf)):
        soft = live_grasp_stiffness(gripper, state, finger).matrix
        assert np.all(np.linalg.eigvalsh(rigid - soft) >= -1e-9 * np.abs(rigid).max())
    assert live_grasp_stiffness(gripper, state, FingerStiffness(math.inf, 1e4, math.inf)).stable
    assert not live_grasp_stiffness(
        gripper, state, FingerStiffness(math.inf, 100.0, math.inf)).stable
    # the x direction alone: two fingertips' U_dd each in series with k_a
    k_a = 3e3
    u_dd = live_grasp_stiffness(gripper, state, RIGID, 0.0).energy_block[0, 0] / 2
    series = live_grasp_stiffness(gripper, state, FingerStiffness(k_a, math.inf, math.inf), 0.0)
    x_only = series.hessian[np.ix_((0, 3, 4), (0, 3, 4))]   # (x, u_l, u_r), gamma fixed
    assert x_only[0, 0] - x_only[0, 1:] @ np.linalg.solve(x_only[1:, 1:], x_only[1:, 0]) == \
        pytest.approx(2 * u_dd * k_a / (u_dd + k_a), rel=1e-9)
