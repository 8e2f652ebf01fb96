# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Watanabe's stability indices and Table I.

I_m (eqs. 8-21), the soft-finger friction set (eqs. 22-31), I_f (eqs. 32-35), Table I.
"""
import math

import numpy as np
import pytest
from scipy.optimize import linprog
import scipy.spatial
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation
from softfinger_ros.core.stability import wrench_space
from softfinger_ros.core.stability.contact import deformation_from_force, SoftContact
from softfinger_ros.core.stability.manipulability import (fingertip_weight, manipulability_index,
                                                          object_weight)
from softfinger_ros.core.stability.paper_example import (contact_angles, EXPONENTS, GRASP_FORCE,
                                                         SECOND_CONTACT_AS_PRINTED,
                                                         SECOND_CONTACT_BALANCED, STIFFNESS_RANGE,
                                                         table_one_contacts,
                                                         table_one_manipulability,
                                                         table_one_wrench_index,
                                                         table_one_wrench_vertices)
from softfinger_ros.core.stability.wrench_space import (contact_radius, friction_polyhedron,
                                                        FrictionModel, linearised_moment_limit,
                                                        minkowski_wrench_bounds,
                                                        moment_friction_coefficient,
                                                        object_wrench_vertices,
                                                        soft_friction_coefficient,
                                                        support_function, wrench_index,
                                                        wrench_index_qhull)


READINGS = (SECOND_CONTACT_BALANCED, SECOND_CONTACT_AS_PRINTED)
K_FOR_WRENCH = (1e4, 3e4, 1e5)   # I_f needs a 6-D hull per point: a coarse sweep of the same range


# ---------------------------------------------------------------- friction set (eqs. 22-31)

def test_soft_friction_coefficient_is_eq_24():
    assert soft_friction_coefficient(30000.0 / math.pi, 1e4 / math.pi) == pytest.approx(3.0)
    # softer (smaller E) with the same surface: more friction
    assert soft_friction_coefficient(1e4, 1e5) > soft_friction_coefficient(1e4, 1e6)


@pytest.mark.parametrize('zeta', EXPONENTS)
def test_contact_radius_law_is_the_geometry_of_eq_1(zeta):
    """
    Trap (a): eq. 26 with zeta = 1/(2 gamma) is a_c^2 = 2 r Δr.

    Δr is from eq. 1 (the chord).
    """
    r, k = 0.01, 3e4
    for f_n in (0.1, 0.5, 1.0):
        dr = deformation_from_force(f_n, k, zeta)
        assert contact_radius(f_n, r, k, zeta) == pytest.approx(math.sqrt(2 * r * dr), rel=1e-12)
    # and so a_c grows as f^gamma: doubling the force multiplies it by 2^(1 / (2 zeta))
    assert contact_radius(2.0, r, k, zeta) / contact_radius(1.0, r, k, zeta) == pytest.approx(
        2.0 ** (1.0 / (2.0 * zeta)))


def test_moment_limit_tangent_at_half_force():
    mu_m, zeta, xi = 2.0, 2.0, 1.0                     # Fig. 3: mu_m = 2, gamma = 0.25
    gamma = 1 / (2 * zeta)
    slope, xi0 = linearised_moment_limit(mu_m, zeta, xi)
    assert xi0 == pytest.approx(0.1 * xi)               # gamma / (2 (1 + gamma)) = 0.1 by hand
    half = xi / 2
    assert slope * (half - xi0) == pytest.approx(mu_m * half ** (1 + gamma))   # touches the curve
    assert slope == pytest.approx(mu_m * (1 + gamma) * half ** gamma)          # with its slope
    for f in np.linspace(0.0, xi, 11):                  # and stays below a convex curve
        assert slope * (f - xi0) <= mu_m * f ** (1 + gamma) + 1e-12


def test_friction_polyhedron_has_L_K_minus_1_plus_3_vertices_on_the_friction_surface():
    mu, mu_mm, xi, xi0, L, K = 0.8, 0.02, 2.0, 0.2, 8, 9
    v = friction_polyhedron(mu, mu_mm, xi, xi0, L, K)
    assert v.shape == (L * (K - 1) + 3, 4) == (67, 4)
    top = v[:-1]
    assert np.all(top[:, 0] == xi)
    # eq. 29's vertices lie on the ellipsoid |f_t|^2 / (mu xi)^2 + m^2 / (mu_mm (xi - xi0))^2 = 1
    np.testing.assert_allclose(np.hypot(top[:, 1], top[:, 2]) ** 2 / (mu * xi) ** 2
                               + top[:, 3] ** 2 / (mu_mm * (xi - xi0)) ** 2, 1.0, rtol=1e-12)
    np.testing.assert_allclose(v[-1], [xi0, 0, 0, 0])
    assert top[0, 3] == pytest.approx(mu_mm * (xi - xi0)) and top[-1, 3] == pytest.approx(
        -mu_mm * (xi - xi0))


# ---------------------------------------------------------------- I_f (eqs. 32-35)

def cross_polytope(scale):
    return scale * np.vstack((np.eye(6), -np.eye(6)))


def test_wrench_index_of_hand_derived_polytopes():
    assert wrench_index(cross_polytope(2.0)).index == pytest.approx(2.0 / math.sqrt(6.0))
    cube = np.array(np.meshgrid(*[[-1.5, 1.5]] * 6)).reshape(6, -1).T
    assert wrench_index(cube).index == pytest.approx(1.5)
    assert wrench_index(cube).force_closure


def test_origin_outside_is_reported_as_no_force_closure():
    """
    The cross-polytope shifted by 3 e_1: eq. 35's minimum is -2 / sqrt(6), by hand.

    Facets of the cross-polytope sum |x_i| <= 1 have normals s / sqrt(6), s in {+-1}^6; shifted by
    3 e_1 their offsets are (1 + 3 s_1) / sqrt(6).
    """
    shifted = cross_polytope(1.0) + np.array([3.0, 0, 0, 0, 0, 0])
    result = wrench_index(shifted)
    assert not result.force_closure and result.exact
    assert result.index == pytest.approx(-2.0 / math.sqrt(6.0), rel=1e-12)


def test_a_thin_but_force_closed_set_is_not_called_degenerate():
    """
    Issue 11.3: semi-axes r_i give I_f = 1 / sqrt(sum 1 / r_i^2) (hand).

    With one axis 1e-11 of a 64 N scale the set is thin, not flat. A width at rounding level
    (1e-17) is flat.
    """
    radii = np.array([64.0] * 5 + [64e-11])
    thin = np.vstack((np.diag(radii), -np.diag(radii)))
    result = wrench_index(thin)
    assert not result.degenerate and result.force_closure and result.exact
    assert result.index == pytest.approx(1.0 / math.sqrt(np.sum(1.0 / radii ** 2)), rel=1e-9)
    flat = thin.copy()
    flat[:, 5] *= 1e-6
    assert wrench_index(flat).degenerate and wrench_index(flat).index == 0.0


def test_a_flat_starting_subset_grows_until_it_has_an_interior():
    """Two points are the extremes along every axis: the first subset is a segment."""
    cloud = np.random.default_rng(4).normal(size=(60, 6))
    points = np.vstack((cloud, 10.0 * np.ones(6), -10.0 * np.ones(6)))
    result = wrench_index(points)
    assert result.exact
    assert result.index == pytest.approx((-ConvexHull(points).equations[:, -1]).min(), rel=1e-12)


def test_no_contact_and_flat_sets_are_answered_not_crashed():
    assert wrench_index(np.zeros((0, 6))).index == 0.0
    flat = cross_polytope(1.0)
    flat[:, 5] = 0.0
    result = wrench_index(flat)
    assert result.index == 0.0 and result.degenerate and result.dimension == 5


def two_contacts(moment_capacity: bool):
    """Two antipodal fingertips on a 40 mm block (gripper-like, z out of the plane)."""
    contacts = [SoftContact([-0.02, 0.003, 0.0], [1, 0, 0], [0, 1, 0], 0.01, 0.002, 5.0, 3e4),
                SoftContact([0.02, -0.001, 0.0], [-1, 0, 0], [0, -1, 0], 0.01, 0.002, 5.0, 3e4)]
    friction = FrictionModel(2e4, shape_constant=0.6 if moment_capacity else 1e-300)
    return object_wrench_vertices(contacts, np.zeros(3), friction, 3e4 / math.pi, [5.0, 5.0], 0.02)


def test_two_point_contacts_cannot_resist_torque_about_their_line():
    points = two_contacts(moment_capacity=False)
    result = wrench_index(points)
    assert result.index == 0.0 and not result.force_closure and result.degenerate
    soft = wrench_index(two_contacts(moment_capacity=True))
    assert soft.index > 0.0 and soft.force_closure


def test_torsion_ratio_is_the_poles_distance_over_the_rings_diameter_by_hand():
    """
    Eqs. 29-31 with the contacts at the object's reference point (no lever arm).

    The poles differ by 2 mu_mm (xi - xi_0) / rho along n, the ring kappa = K // 2 has the
    diameter 2 mu xi sin(pi (K // 2) / K); the ratio falls as xi^gamma (eq. 27): the lighter
    contact gives the smaller one, which is returned.
    """
    forces, rho, modulus, friction = [5.0, 0.2], 0.02, 3e4 / math.pi, FrictionModel(2e4)
    contacts = [SoftContact(np.zeros(3), [1, 0, 0], [0, 1, 0], 0.01, 0.002, xi, 3e4)
                for xi in forces]
    points = object_wrench_vertices(contacts, np.zeros(3), friction, modulus, forces, rho)
    mu = soft_friction_coefficient(friction.roughness_shear_product, modulus)
    mu_m = moment_friction_coefficient(mu, friction.shape_constant, 0.01, 3e4, 2.0)
    by_hand = []
    for xi in forces:
        mu_mm, xi_0 = linearised_moment_limit(mu_m, 2.0, xi)
        by_hand.append(mu_mm * (xi - xi_0) / (rho * mu * xi * math.sin(math.pi * 4 / 9)))
    assert by_hand[1] < by_hand[0]
    assert wrench_space.torsion_ratio(points, 8, 9) == pytest.approx(by_hand[1], rel=1e-12)


def linprog_support(points, direction):
    """Max u.w over w = sum lambda_k v_k, sum lambda = 1, lambda >= 0 (independent of qhull)."""
    n = len(points)
    res = linprog(-(points @ direction), A_eq=np.ones((1, n)), b_eq=[1.0],
                  bounds=[(0, None)] * n, method='highs')
    return -res.fun


def linprog_radial(points, direction):
    """Max t with t u in the hull: a point of the hull on the ray u."""
    n = len(points)
    cost = np.zeros(n + 1)
    cost[-1] = -1
    a_eq = np.zeros((7, n + 1))
    a_eq[:6, :n] = points.T
    a_eq[:6, -1] = -direction
    a_eq[6, :n] = 1
    res = linprog(cost, A_eq=a_eq, b_eq=np.r_[np.zeros(6), 1.0],
                  bounds=[(0, None)] * n + [(None, None)], method='highs')
    return -res.fun


def test_wrench_index_agrees_with_linear_programmes_bounding_the_inscribed_radius():
    points = two_contacts(moment_capacity=True)
    result = wrench_index(points)
    rng = np.random.default_rng(7)
    directions = rng.normal(size=(40, 6))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    # upper bound: the inscribed radius is at most the support in any direction ...
    upper = min(linprog_support(points, u) for u in directions)
    assert result.index <= upper + 1e-9
    # ... and equals it in the direction of the nearest facet
    assert linprog_support(points, result.facet_normal) == pytest.approx(result.index, rel=1e-9)
    # lower bound: a cross-polytope of points found on the +-axes lies inside the hull
    radial = np.array([[linprog_radial(points, s * e) for e in np.eye(6)] for s in (1, -1)]).min(0)
    lower = 1.0 / math.sqrt(np.sum(1.0 / radial ** 2))
    assert 0.0 < lower <= result.index + 1e-12


@pytest.mark.parametrize('reading', READINGS)
def test_fast_wrench_index_equals_scipys_convex_hull_and_its_facet_is_a_support_plane(reading):
    """
    Against scipy's ConvexHull over all points and a linear programme for the support function.

    The hull gives eq. 35 as the minimum facet offset; the programme gives the support function in
    the reported direction (no qhull at all).
    """
    for k in (1e4, 6e4):
        points = table_one_wrench_vertices(k, 1.5 + 1 / 6, reading)
        fast = wrench_index(points)
        plain = (-ConvexHull(points).equations[:, -1]).min()
        assert fast.exact and fast.index == pytest.approx(plain, rel=1e-9)
        assert linprog_support(points, fast.facet_normal) == pytest.approx(fast.index, rel=1e-9)


def test_near_degenerate_set_that_breaks_incremental_qhull_is_answered():
    """This Table I point set makes scipy's incremental qhull end the process."""
    points = table_one_wrench_vertices(9e4, 1.5 + 1 / 3, SECOND_CONTACT_AS_PRINTED)
    plain = (-ConvexHull(points).equations[:, -1]).min()
    assert wrench_index(points).index == pytest.approx(plain, rel=1e-9)


@pytest.mark.parametrize('method', [wrench_index, wrench_index_qhull])
def test_the_set_where_default_qhull_fails_gets_a_facet_that_bounds_every_point(method):
    """
    Issue 11.2: 180 deg, zeta = 2, k = 4e4. Default qhull raises.

    Its 'Q12' retry returned 0.466947 with a facet that 4e-3 N of the points lie beyond. The
    joggled hull ('QJ', accurate to its joggle) gives 0.4672679; the reported facet must be a
    support plane of every point (an LP computes the support independently of qhull) and the value
    agree with the joggled hull.
    """
    tricky = table_one_wrench_vertices(4e4, 2.0, SECOND_CONTACT_BALANCED)
    result = method(tricky)
    assert result.exact and result.force_closure
    assert (tricky @ result.facet_normal).max() <= result.index + 1e-12 * np.abs(tricky).max()
    assert linprog_support(tricky, result.facet_normal) == pytest.approx(result.index, rel=1e-10)
    joggled = (-ConvexHull(tricky, qhull_options='QJ').equations[:, -1]).min()
    assert result.index == pytest.approx(joggled, rel=1e-7)
    assert abs(result.index - 0.466947) > 3e-4


@pytest.mark.parametrize('k, zeta, reading', [(1e4, 1.5, SECOND_CONTACT_BALANCED),
                                              (4e4, 2.0, SECOND_CONTACT_BALANCED),
                                              (1e5, 2.0, SECOND_CONTACT_AS_PRINTED)])
def test_hull_facets_bound_every_point_and_reach_the_default_hulls_minimum(k, zeta, reading):
    """
    Issue 12.2: _hull_facets tries unmerged qhull ('Q0') first.

    Whatever path it takes, every facet it returns must bound every point (the completeness the
    subset certificate needs) and the nearest one match the default-option hull over the same
    points.
    """
    points = table_one_wrench_vertices(k, zeta, reading)
    normals, offsets, joggled = wrench_space._hull_facets(points)
    scale = np.abs(points).max()
    if not joggled:
        assert (points @ normals.T - offsets).max() <= 1e-11 * scale
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    nearest = wrench_space._nearest_verified(points, normals, offsets, joggled, 1e-12 * scale)
    assert nearest[2]
    assert nearest[1] == pytest.approx(wrench_index_qhull(points).index, rel=1e-9)


def test_an_unmerged_hull_with_a_point_beyond_a_facet_is_refused(monkeypatch):
    """
    A non-convex unmerged hull (a facet that some point lies beyond) must not be used.

    The subset certificate needs every facet of hull(S). Simulated by pushing one facet inward.
    """
    cube = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
    assert wrench_space._unmerged_hull(cube) is not None

    class Dented:
        def __init__(self, points, qhull_options=None):
            self.equations = ConvexHull(points).equations.copy()
            self.equations[0, -1] += 1e-9             # offset 1 - 1e-9: a vertex lies beyond

    monkeypatch.setattr(scipy.spatial, 'ConvexHull', Dented)    # imported where it is used
    assert wrench_space._unmerged_hull(cube) is None


def test_a_shrunk_hull_bounds_the_inscribed_radius_from_below_by_its_shrink():
    """
    Issue 12.2: the shrunk set S' gives (1 - SHRINK) I_f(S) <= I_f(S') <= I_f(S).

    S' = {c_i p_i}, c_i in [1 - SHRINK, 1), lies inside hull(S) and contains (1 - SHRINK) hull(S),
    hence the bounds; I_f(S) here from the default-option hull. Table I at 180 deg (exactly
    coplanar rings, three-fold symmetric) and a random set around the origin.
    """
    random = np.random.default_rng(4).normal(size=(60, 6))
    for points in (table_one_wrench_vertices(1e5, 2.0, SECOND_CONTACT_BALANCED), random):
        plain = (-ConvexHull(points).equations[:, -1]).min()
        normals, offsets = wrench_space._shrunk_facets(points, np.abs(points).max())
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
        assert (1.0 - wrench_space.SHRINK) * plain - 1e-15 <= offsets.min() <= plain + 1e-15
        assert offsets.min() < plain        # the shrink is real: the bound is not the value


def test_a_hull_shrunk_towards_an_inner_point_stays_inside_and_within_its_shrink():
    """
    S shrunk towards z in hull(S): hull(S') inside hull(S), h_S' >= h_S - SHRINK (h_S - u.z).

    The first round of wrench_index, before the origin is known to be inside: z is the centroid
    of S, here far from the origin (a set around (3, 0, ..)), so that shrinking towards the
    origin instead would leave hull(S) and fail the first bound. Every facet (u, b') of hull(S')
    is checked against h_S(u), the support of S in its direction.
    """
    random = np.random.default_rng(5).normal(size=(60, 6)) + [3.0, 0, 0, 0, 0, 0]
    for points in (table_one_wrench_vertices(1e5, 2.0, SECOND_CONTACT_BALANCED), random):
        centre = points.mean(axis=0)
        normals, offsets = wrench_space._shrunk_facets(points, np.abs(points).max(), centre)
        support = (points @ normals.T).max(axis=0)
        scale = np.abs(points).max()
        assert np.all(offsets <= support + 1e-13 * scale)          # inside hull(S)
        gap = wrench_space.SHRINK * (support - normals @ centre)
        assert np.all(offsets >= support - gap - 1e-13 * scale)    # by its shrink at most
        assert (support - offsets).max() > 1e-3 * gap.max()        # the shrink is real


@pytest.mark.parametrize('k, zeta', [(1e5, 2.0), (4e4, 2.0), (1e5, 1.5)])
def test_symmetric_table_one_sets_are_certified_from_a_shrunk_subset(monkeypatch, k, zeta):
    """
    Issue 12.2: the 180 deg sets where unmerged qhull fails on the exact points.

    wrench_index hulls a shrunk subset and reports the facet of the full hull refitted through the
    real points: equal to the default-option hull over all points (1e-9), a support plane by a
    linear programme (no qhull), from fewer points than all.
    """
    calls = []
    shrunk = wrench_space._shrunk_facets
    monkeypatch.setattr(wrench_space, '_shrunk_facets',
                        lambda subset, scale, centre=None: calls.append(len(subset))
                        or shrunk(subset, scale, centre))
    points = table_one_wrench_vertices(k, zeta, SECOND_CONTACT_BALANCED)
    result = table_one_wrench_index(k, zeta, SECOND_CONTACT_BALANCED)
    assert calls and result.exact and result.hull_points < len(points)
    plain = (-ConvexHull(points, qhull_options='QJ' if (k, zeta) == (4e4, 2.0) else None)
             .equations[:, -1]).min()
    assert result.index == pytest.approx(plain, rel=1e-9)
    assert linprog_support(points, result.facet_normal) == pytest.approx(result.index, rel=1e-10)


def test_a_refined_facet_outside_the_certificate_is_not_reported(monkeypatch):
    """
    The shrunk hull's smallest offset b' bounds I_f from below.

    A refined facet whose offset b exceeds b' by more than CERTIFICATE_RELATIVE b' proves nothing
    and must not be reported (simulated: every refined offset moved out by 1e-6 of itself).
    """
    refine = wrench_space._refine_facet

    def loose(points, normal, tolerance):
        refined = refine(points, normal, tolerance)
        return None if refined is None else (refined[0], refined[1] * (1.0 + 1e-6))

    monkeypatch.setattr(wrench_space, '_refine_facet', loose)
    points = table_one_wrench_vertices(1e5, 2.0, SECOND_CONTACT_BALANCED)
    plain = (-ConvexHull(points).equations[:, -1]).min()
    result = wrench_index(points, wrench_space.polyhedron_seed(8, 9, points))
    assert result.index == pytest.approx(plain, rel=1e-9)


def test_the_origin_test_decides_force_closure_by_a_linear_programme():
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    assert wrench_space._origin_in_hull(cube)
    assert wrench_space._origin_in_hull(cube + np.r_[1.0, 0, 0, 0, 0, 0])     # on a facet
    assert not wrench_space._origin_in_hull(cube + np.r_[1.0 + 1e-3, 0, 0, 0, 0, 0])


def test_indices_do_not_depend_on_the_object_frame_orientation():
    rotation = Rotation.from_euler('xyz', [0.3, -1.1, 2.0]).as_matrix()
    offset = np.array([0.01, -0.02, 0.03])
    contacts = table_one_contacts(3e4, 2.0)
    moved = [c.rotated(rotation, offset) for c in contacts]
    weights = [fingertip_weight(0.01)] * 3
    im = manipulability_index(contacts, np.zeros(3), weights, object_weight(0.025))
    im_moved = manipulability_index(moved, offset, weights, object_weight(0.025))
    assert im_moved == pytest.approx(im, rel=1e-10)
    friction = FrictionModel(30000.0 / math.pi)
    i_f = wrench_index(object_wrench_vertices(contacts, np.zeros(3), friction, 3e4 / math.pi,
                                              [1.0] * 3, 0.025)).index
    i_f_moved = wrench_index(object_wrench_vertices(moved, offset, friction, 3e4 / math.pi,
                                                    [1.0] * 3, 0.025)).index
    assert i_f_moved == pytest.approx(i_f, rel=1e-9)


def test_minkowski_bounds_bracket_the_exact_minkowski_sum():
    """Eq. 33 on a polyhedron small enough (L = 3, K = 2: 6 vertices, 36 sums) to hull exactly."""
    contacts = [SoftContact([-0.02, 0.003, 0.0], [1, 0, 0], [0, 1, 0], 0.01, 0.002, 1.0, 3e4),
                SoftContact([0.02, -0.001, 0.0], [-1, 0, 0], [0, -1, 0], 0.01, 0.002, 1.0, 3e4)]
    friction = FrictionModel(3e4 / math.pi * 0.8, 0.6, 3, 2)
    points = object_wrench_vertices(contacts, np.zeros(3), friction, 3e4 / math.pi, [1, 1], 0.02)
    per_contact = np.split(points, 2)
    sums = (per_contact[0][:, None, :] + per_contact[1][None, :, :]).reshape(-1, 6)
    exact = (-ConvexHull(sums).equations[:, -1]).min()
    directions = np.random.default_rng(3).normal(size=(500, 6))
    lower, upper = minkowski_wrench_bounds(per_contact, directions)
    assert 0.0 < lower <= exact + 1e-12 <= upper + 2e-12
    assert upper == pytest.approx(support_function(sums, directions / np.linalg.norm(
        directions, axis=1)[:, None]).min(), rel=1e-12)


# ---------------------------------------------------------------- I_m (eqs. 8-21)

def test_manipulability_of_one_contact_by_hand():
    """
    One contact at the object origin: I_m = sqrt(1 + (1 - Δr/r)^2).

    The weights are W_fi = diag(1,1,1,r^2..), W_o = I.

    By hand: G_fi^T W_fi^-1 G_fi = diag(I + (rho/r)^2 (I - n n^T), 1/r^2) with rho = r - Δr; after
    eliminating Δr', A_3 = diag((I - n n^T) / (1 + (rho/r)^2), r^2 n n^T), so for r < 1 m the
    largest eigenvalue is 1 / (1 + (rho/r)^2).
    """
    r = 0.01
    for dr in (0.0, 0.002, 0.005, 0.01):
        contact = SoftContact([0, 0, 0], [0, 0, 1], [1, 0, 0], r, dr, 1.0, 1e4)
        im = manipulability_index([contact], np.zeros(3), [fingertip_weight(r)], np.eye(6))
        assert im == pytest.approx(math.sqrt(1.0 + (1.0 - dr / r) ** 2), rel=1e-12)


def test_deformation_lowers_manipulability_eq_17():
    def im(dr):
        contacts = [SoftContact(c.position, c.normal, c.tangent, c.radius, dr, c.normal_force,
                                c.stiffness) for c in table_one_contacts(3e4, 2.0)]
        return manipulability_index(contacts, np.zeros(3), [fingertip_weight(0.01)] * 3,
                                    object_weight(0.025))
    values = [im(dr) for dr in (0.0, 0.001, 0.003, 0.006, 0.01)]
    assert all(b < a for a, b in zip(values, values[1:]))


# ---------------------------------------------------------------- Table I (Figs. 7-8)

def test_grasp_force_balances_only_with_the_second_contact_at_180_degrees():
    """
    Trap (b): the I_m grasping force is normal to the faces.

    It balances with p_c2 at 180 deg.
    """
    forces = GRASP_FORCE.reshape(3, 3)
    for reading, balanced in ((SECOND_CONTACT_BALANCED, True), (SECOND_CONTACT_AS_PRINTED, False)):
        positions = [0.025 * np.array([math.cos(a), math.sin(a), 0])
                     for a in contact_angles(reading)]
        torque = sum(np.cross(p, f) for p, f in zip(positions, forces))
        np.testing.assert_allclose(forces.sum(axis=0), 0.0, atol=1e-12)
        assert (np.linalg.norm(torque) < 1e-6) == balanced
        contacts = table_one_contacts(3e4, 2.0, reading)
        tangential = [np.linalg.norm(f - (f @ c.normal) * c.normal)
                      for f, c in zip(forces, contacts)]
        assert (max(tangential) < 1e-3) == balanced
    printed = table_one_contacts(3e4, 2.0, SECOND_CONTACT_AS_PRINTED)
    assert [c.normal_force for c in printed] == pytest.approx([0.866, 0.433, 0.866], abs=1e-3)


@pytest.mark.parametrize('reading', READINGS)
def test_manipulability_rises_with_stiffness_fig_7(reading):
    for zeta in EXPONENTS:
        values = [table_one_manipulability(k, zeta, reading) for k in STIFFNESS_RANGE]
        assert all(b > a for a, b in zip(values, values[1:]))


@pytest.mark.parametrize('reading', READINGS)
def test_manipulability_falls_with_zeta_so_rises_with_gamma(reading):
    """
    Trap (a): the text's 'with the increase of gamma, manipulability decreases'.

    It holds for zeta.
    """
    for k in STIFFNESS_RANGE:
        by_zeta = [table_one_manipulability(k, zeta, reading) for zeta in EXPONENTS]
        assert all(b < a for a, b in zip(by_zeta, by_zeta[1:]))          # falls with zeta


@pytest.fixture(scope='module')
def wrench_table():
    return {(reading, zeta, k): table_one_wrench_index(k, zeta, reading)
            for reading in READINGS for zeta in EXPONENTS for k in K_FOR_WRENCH}


@pytest.mark.parametrize('reading', READINGS)
def test_generable_wrench_falls_with_stiffness_fig_8(wrench_table, reading):
    for zeta in EXPONENTS:
        values = [wrench_table[reading, zeta, k].index for k in K_FOR_WRENCH]
        assert all(r.force_closure for r in (wrench_table[reading, zeta, k] for k in K_FOR_WRENCH))
        assert all(b < a for a, b in zip(values, values[1:]))


@pytest.mark.parametrize('reading', READINGS)
def test_generable_wrench_rises_with_zeta_so_falls_with_gamma(wrench_table, reading):
    """
    Trap (a): 'with the increase of gamma, generable object wrenches increase' holds for zeta.

    The moment limit mu_m f^(1 + gamma) = alpha mu sqrt(2 r) (f / k)^gamma f shrinks as gamma grows
    (f / k < 1), so I_f cannot grow with gamma; the effect of k (through mu = 30000 / k) dominates.
    """
    for k in K_FOR_WRENCH:
        by_zeta = [wrench_table[reading, zeta, k].index for zeta in EXPONENTS]
        assert all(b >= a - 1e-12 for a, b in zip(by_zeta, by_zeta[1:]))
    k = K_FOR_WRENCH[-1]
    by_zeta = [wrench_table[reading, zeta, k].index for zeta in EXPONENTS]
    assert by_zeta[-1] > by_zeta[0]                                        # strictly, at high k
    spread_k = wrench_table[reading, 2.0, K_FOR_WRENCH[0]].index / wrench_table[
        reading, 2.0, K_FOR_WRENCH[-1]].index
    assert spread_k > by_zeta[-1] / by_zeta[0]                             # k matters more


def test_moment_coefficient_shrinks_with_gamma():
    mu = 1.0
    values = [moment_friction_coefficient(mu, 0.6, 0.01, 3e4, zeta) * 0.5 ** (1 + 1 / (2 * zeta))
              for zeta in EXPONENTS]
    assert all(b > a for a, b in zip(values, values[1:]))  # rises with zeta = falls with gamma
