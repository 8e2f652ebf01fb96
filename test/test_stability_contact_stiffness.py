# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Cutkosky & Wright Secs. 4-5: the block's grasp stiffness for pointed, curved and soft fingertips.

Every model is checked against a finite-difference Hessian of the *exact* potential written out
here from the contact kinematics (no small-angle expansion), then against the paper's conclusions.
"""
import math

import numpy as np
import pytest
from softfinger_ros.core.stability.contact_stiffness import (curved_grasp_stiffness,
                                                             FingerStiffness, PadStiffness,
                                                             pointed_grasp_stiffness,
                                                             soft_grasp_stiffness,
                                                             soft_pad_stiffness)


W, F, LEVER = 0.04, 5.0, 0.03          # block length [m], grasp force [N], lever [m]
FINGER = FingerStiffness(2000.0, 1500.0, 4.0)


def rot(angle):
    return np.array([math.cos(angle), math.sin(angle)])


def pointed_potential(z, finger, f, w, lever):
    x, y, g, al, ar = z
    p = np.array([x, y])
    q_l, q_r = p - 0.5 * w * rot(g), p + 0.5 * w * rot(g)
    pivot_l = q_l - lever * rot(al) - np.array([-w / 2 - lever, 0.0])
    pivot_r = q_r + lever * rot(ar) - np.array([w / 2 + lever, 0.0])
    u_l, v_l, u_r, v_r = pivot_l[0], pivot_l[1], -pivot_r[0], pivot_r[1]
    return (0.5 * finger.k_a * (u_l ** 2 + u_r ** 2) + 0.5 * finger.k_b * (v_l ** 2 + v_r ** 2)
            + 0.5 * finger.k_alpha * (al ** 2 + ar ** 2) - f * (u_l + u_r))


def curved_potential(z, finger, f, w, r):
    x, y, g, al, ar = z
    p, c, s = np.array([x, y]), math.cos(g), math.sin(g)
    R = np.array([[c, -s], [s, c]])
    centre_l = p + R @ [-(w / 2 + r), r * (g - al)]
    centre_r = p + R @ [w / 2 + r, r * (ar - g)]
    u_l, v_l = centre_l[0] + w / 2 + r, centre_l[1]
    u_r, v_r = -(centre_r[0] - w / 2 - r), centre_r[1]
    return (0.5 * finger.k_a * (u_l ** 2 + u_r ** 2) + 0.5 * finger.k_b * (v_l ** 2 + v_r ** 2)
            + 0.5 * finger.k_alpha * (al ** 2 + ar ** 2) - f * (u_l + u_r))


def soft_potential(z, finger, pad, f, w, lever, object_frame=False):
    """
    Return the potential of the glued pad in either reading of Sec. 5.3's preload frame.

    Compression and shear along the finger's axes (the library's reading), or with
    ``object_frame`` along the object's rotated face normal and face (the pad turns with the
    object).
    """
    x, y, g, ul, vl, al, ur, vr, ar = z
    p = np.array([x, y])
    q_l, q_r = p - 0.5 * w * rot(g), p + 0.5 * w * rot(g)
    tip_l = np.array([-w / 2 - lever + ul, vl]) + lever * rot(al)
    tip_r = np.array([w / 2 + lever - ur, vr]) - lever * rot(ar)
    n = rot(g) if object_frame else np.array([1.0, 0.0])
    t = np.array([-n[1], n[0]])
    dn_l, dt_l = (q_l - tip_l) @ n, (q_l - tip_l) @ t
    dn_r, dt_r = (tip_r - q_r) @ n, (q_r - tip_r) @ t
    fingers = (0.5 * finger.k_a * (ul ** 2 + ur ** 2) + 0.5 * finger.k_b * (vl ** 2 + vr ** 2)
               + 0.5 * finger.k_alpha * (al ** 2 + ar ** 2) - f * (ul + ur))
    pads = (0.5 * pad.normal * (dn_l ** 2 + dn_r ** 2) - f * (dn_l + dn_r)
            + 0.5 * pad.shear * (dt_l ** 2 + dt_r ** 2)
            + 0.5 * pad.bending * ((g - al) ** 2 + (g - ar) ** 2))
    return fingers + pads


def glued_potential(q, finger, f, w, lever):
    """
    Return the potential of a flat finger glued to the face.

    The finger turns with the object; its tip is the face point.
    """
    x, y, g = q
    return pointed_potential([x, y, g, g, g], finger, f, w, lever)


def fd_hessian(fun, size, h=1e-5):
    hessian = np.zeros((size, size))
    e = np.eye(size) * h
    for i in range(size):
        for j in range(size):
            hessian[i, j] = (fun(e[i] + e[j]) - fun(e[i] - e[j]) - fun(-e[i] + e[j])
                             + fun(-e[i] - e[j])) / (4 * h * h)
    return hessian


def schur(hessian):
    a, b, d = hessian[:3, :3], hessian[:3, 3:], hessian[3:, 3:]
    return a - b @ np.linalg.solve(d, b.T)


def test_pointed_matches_exact_potential():
    result = pointed_grasp_stiffness(FINGER, F, W, LEVER)
    exact = fd_hessian(lambda z: pointed_potential(z, FINGER, F, W, LEVER), 5)
    np.testing.assert_allclose(result.hessian, exact, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(result.matrix, schur(exact), rtol=1e-5, atol=1e-4)


def test_curved_matches_exact_rolling_potential():
    result = curved_grasp_stiffness(FINGER, F, W, 0.015)
    exact = fd_hessian(lambda z: curved_potential(z, FINGER, F, W, 0.015), 5)
    np.testing.assert_allclose(result.hessian, exact, rtol=1e-5, atol=1e-4)


def test_soft_matches_exact_potential():
    pad = PadStiffness(8000.0, 2500.0, 0.7)
    result = soft_grasp_stiffness(FINGER, F, W, pad, LEVER)
    exact = fd_hessian(lambda z: soft_potential(z, FINGER, pad, F, W, LEVER), 9)
    np.testing.assert_allclose(result.hessian, exact, rtol=1e-5, atol=1e-3)


def test_pointed_closed_form_with_rigid_rotation():
    """k_alpha -> inf: K = diag(2 k_a, 2 k_b, k_b w^2 / 2 - f_a w) (derived by hand)."""
    finger = FingerStiffness(2000.0, 1500.0, math.inf)
    k = pointed_grasp_stiffness(finger, F, W, LEVER).matrix
    np.testing.assert_allclose(k, np.diag(
        [4000.0, 3000.0, 1500.0 * W ** 2 / 2 - F * W]), atol=1e-12)


def test_symmetric_grasp_has_no_x_coupling_in_the_exact_potentials_either():
    """
    Cutkosky's three models couple x to nothing.

    The reduced K agrees with the Schur complement of the finite-difference Hessians of the exact
    potentials written out above.
    """
    pad = PadStiffness(8000.0, 2500.0, 0.7)
    for result, exact in (
            (pointed_grasp_stiffness(FINGER, F, W, LEVER),
             fd_hessian(lambda z: pointed_potential(z, FINGER, F, W, LEVER), 5)),
            (curved_grasp_stiffness(FINGER, F, W, 0.01),
             fd_hessian(lambda z: curved_potential(z, FINGER, F, W, 0.01), 5)),
            (soft_grasp_stiffness(FINGER, F, W, pad, LEVER),
             fd_hessian(lambda z: soft_potential(z, FINGER, pad, F, W, LEVER), 9))):
        reference = schur(exact)
        np.testing.assert_allclose(result.matrix, reference, rtol=1e-4, atol=1e-3)
        assert abs(reference[0, 1]) < 1e-3 and abs(reference[0, 2]) < 1e-3
        assert abs(result.matrix[0, 1]) < 1e-9 and abs(result.matrix[0, 2]) < 1e-9


def test_stiffer_fingers_stabilise():
    soft = FingerStiffness(2000.0, 200.0, 0.5)
    stiff = FingerStiffness(2000.0, 2000.0, 5.0)
    for model in (lambda fg: pointed_grasp_stiffness(fg, F, W, LEVER),
                  lambda fg: curved_grasp_stiffness(fg, F, W, 0.01)):
        weak, strong = model(soft), model(stiff)
        assert np.all(strong.eigenvalues >= weak.eigenvalues - 1e-9)
        assert strong.eigenvalues[0] > weak.eigenvalues[0]
    assert pointed_grasp_stiffness(stiff, F, W, LEVER).stable
    assert not pointed_grasp_stiffness(soft, F, W, LEVER).stable
    # rolling helps: the same weak fingers with curved tips hold the block
    assert curved_grasp_stiffness(soft, F, W, 0.01).stable


def test_pointed_free_pivot_is_unstable_sideways():
    """k_alpha < f_a l: the preload turns the finger about its axis (Sec. 5.1, y instability)."""
    assert not pointed_grasp_stiffness(FingerStiffness(2000.0, 1500.0, 0.9 * F * LEVER),
                                       F, W, LEVER).stable
    assert pointed_grasp_stiffness(FingerStiffness(2000.0, 1500.0, 1.5 * F * LEVER),
                                   F, W, LEVER).matrix[1, 1] > 0


def test_larger_grasp_force_destabilises_pointed_fingers():
    forces = np.linspace(0.0, 40.0, 9)
    k_rot = [pointed_grasp_stiffness(FINGER, f, W, LEVER).rotational for f in forces]
    assert np.all(np.diff(k_rot) < 0)
    assert pointed_grasp_stiffness(FINGER, 1.0, W, LEVER).stable
    assert not pointed_grasp_stiffness(FINGER, 40.0, W, LEVER).stable


def test_longer_block_is_more_stable():
    finger = FingerStiffness(2000.0, 1500.0, math.inf)
    lengths = np.linspace(0.005, 0.08, 10)
    k_rot = [pointed_grasp_stiffness(finger, F, w, LEVER).rotational for w in lengths]
    assert np.all(np.diff(k_rot) > 0)
    assert not pointed_grasp_stiffness(finger, F, 0.005, LEVER).stable      # f > k_b w / 2
    assert pointed_grasp_stiffness(finger, F, 0.08, LEVER).stable


@pytest.mark.parametrize('k_b', [1e-3, 1e-6, 0.0])
def test_curved_tip_larger_than_half_block_is_rotationally_stable_without_finger_stiffness(k_b):
    """Sec. 5.2: fingers that do not turn (k_alpha >> k_b), k_b -> 0: K_gamma = f_a (2 r_f - w)."""
    finger = FingerStiffness(2000.0, k_b, math.inf)
    above = curved_grasp_stiffness(finger, F, W, 0.6 * W).rotational
    below = curved_grasp_stiffness(finger, F, W, 0.4 * W).rotational
    at = curved_grasp_stiffness(finger, F, W, 0.5 * W).rotational
    assert above > 0 > below
    assert at == pytest.approx(0.5 * k_b * W ** 2, abs=1e-12)       # -1/2 k_b w^2 dgamma, Sec. 5.2
    assert above == pytest.approx(0.5 * k_b * W ** 2 + F * (1.2 * W - W), rel=1e-12)


def test_curved_with_vanishing_radius_is_a_pointed_finger_turning_about_its_tip():
    """
    r_f -> 0: rolling on a vanishing arc is the pointed tip with its axis at the tip (lever 0).

    Checked against the finite-difference Hessian of the exact pointed potential.
    """
    exact = fd_hessian(lambda z: pointed_potential(z, FINGER, F, W, 0.0), 5)
    np.testing.assert_allclose(curved_grasp_stiffness(FINGER, F, W, 1e-9).hessian, exact,
                               rtol=1e-5, atol=1e-4)
    assert curved_grasp_stiffness(FINGER, F, W, 1e-9).rotational == pytest.approx(
        schur(exact)[2, 2], rel=1e-5)


def test_soft_small_contact_area_tends_to_point_contact():
    """B -> 0 with k_p >> k_b (Sec. 5.3): the soft result becomes the pointed one."""
    k_p = 1e6 * FINGER.k_b
    soft = soft_grasp_stiffness(FINGER, F, W, soft_pad_stiffness(k_p, 1e-16), LEVER).matrix
    pointed = pointed_grasp_stiffness(FINGER, F, W, LEVER).matrix
    np.testing.assert_allclose(soft, pointed, rtol=2e-5, atol=1e-6)
    larger = soft_grasp_stiffness(FINGER, F, W, soft_pad_stiffness(k_p, 1e-6), LEVER).matrix
    assert abs(larger[2, 2] - pointed[2, 2]) > 100 * abs(soft[2, 2] - pointed[2, 2])


def test_soft_large_contact_area_tends_to_glued_flat_finger():
    k_p = 1e7 * FINGER.k_b
    soft = soft_grasp_stiffness(FINGER, F, W, soft_pad_stiffness(k_p, 1.0), LEVER).matrix
    glued = fd_hessian(lambda q: glued_potential(q, FINGER, F, W, LEVER), 3)
    np.testing.assert_allclose(soft, glued, rtol=1e-4, atol=1e-3)
    pointed = pointed_grasp_stiffness(FINGER, F, W, LEVER).matrix
    assert soft[2, 2] > pointed[2, 2] + 1.0     # the glued contact resists rotation far better


def test_rigid_fingers_leave_only_the_pads():
    """K -> inf everywhere: K = diag(2 k_n, 2 k_s, 2 k_theta + k_s w^2 / 2 - f_a w)."""
    pad = PadStiffness(8000.0, 2500.0, 0.7)
    k = soft_grasp_stiffness(FingerStiffness(
        math.inf, math.inf, math.inf), F, W, pad, LEVER).matrix
    np.testing.assert_allclose(k, np.diag([16000.0, 5000.0, 1.4 + 2500.0 * W ** 2 / 2 - F * W]),
                               atol=1e-9)


def test_soft_pad_preload_frame_is_a_reading_and_the_other_one_is_computed_beside_it():
    """
    Sec. 5.3 does not say in which frame the pad carries the preload.

    Chosen: along the finger's axes (the glued-pad -f_a w on gamma gamma, as for the pointed
    finger). Other reading: along the object's face, which turns with it: +f_a w instead, i.e.
    K_gamma gamma larger by 2 f_a w with rigid fingers (by hand: the face point's lever w / 2 turns
    the preload with it). With the pad of these tests: 3.2 (chosen) vs 3.6 N m/rad.
    """
    pad = PadStiffness(8000.0, 2500.0, 0.7)
    rigid = FingerStiffness(math.inf, math.inf, math.inf)
    chosen = soft_grasp_stiffness(rigid, F, W, pad, LEVER).rotational
    held = [0.0] * 6                                       # rigid fingers: only (x, y, gamma) move
    other = fd_hessian(lambda q: soft_potential([*q, *held], FINGER, pad, F, W, LEVER,
                                                object_frame=True), 3)[2, 2]
    assert chosen == pytest.approx(2 * 0.7 + 2500.0 * W ** 2 / 2 - F * W, rel=1e-12)   # 3.2
    assert chosen == pytest.approx(3.2, rel=1e-12)
    assert other == pytest.approx(chosen + 2 * F * W, rel=1e-5)
    assert other == pytest.approx(3.6, rel=1e-5)
    finger_frame = fd_hessian(lambda z: soft_potential(z, FINGER, pad, F, W, LEVER), 9)
    np.testing.assert_allclose(soft_grasp_stiffness(FINGER, F, W, pad, LEVER).hessian,
                               finger_frame, rtol=1e-5, atol=1e-3)
