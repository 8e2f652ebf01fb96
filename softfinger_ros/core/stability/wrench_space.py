# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Generable object wrench and the index I_f (Watanabe, eqs. 22-35).

Soft-finger friction (eqs. 22-27): tangential force up to ``mu f_n`` with ``mu_soft = Q(1 - nu^2)
tau_shearing / E`` (eq. 24) and a moment about the normal up to ``mu_m f_n^(1 + gamma)`` (eq. 27),
``mu_m = alpha_i alpha_ci mu`` with the contact-radius law ``a_c = alpha_c f_n^gamma``,
``alpha_c^2 = 2 r / k^(2 gamma)``, ``gamma = 1 / (2 zeta)`` (eq. 26).

The moment limit is replaced by its tangent at ``f_n = xi / 2`` (Fig. 3), ``mu_mm (f_n - xi_0)``,
and the friction set at ``f_n = xi`` by the polyhedron of eq. 29 (``L (K - 1) + 2`` vertices), to
which eq. 31 adds the vertex ``xi_0 n``: ``L (K - 1) + 3`` vertices per contact. Eq. 32 is the
convex hull of all contacts' vertices in the object frame; I_f (eq. 35) is the smallest facet
offset ``min_i b_i / |a_i|`` of that hull: positive (the radius of the largest origin-centred ball
inside it) exactly when the grasp is force closure.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence, TYPE_CHECKING

import numpy as np
from softfinger_ros.core.stability.contact import SoftContact

if TYPE_CHECKING:
    from scipy.spatial import ConvexHull


def import_solvers() -> None:
    """
    Import the scipy solvers of the wrench index now (qhull, linprog).

    The functions below import them where they use them, so that what never evaluates I_f starts
    without scipy; a process that evaluates it on a timer calls this at start-up, so that its
    first evaluation does not wait the import out.
    """
    from scipy.optimize import linprog  # noqa: F401
    from scipy.spatial import ConvexHull  # noqa: F401


def soft_friction_coefficient(roughness_shear_product: float, young_modulus: float) -> float:
    """
    mu_soft = Q (1 - nu^2) tau_shearing / E (eq. 24).

    ``roughness_shear_product`` [Pa], E [Pa].
    """
    return roughness_shear_product / young_modulus


def contact_radius_coefficient(fingertip_radius: float, stiffness: float,
                               exponent: float) -> float:
    """alpha_c = sqrt(2 r / k^(2 gamma)) with gamma = 1 / (2 zeta) (eq. 26)."""
    gamma = 1.0 / (2.0 * exponent)
    return math.sqrt(2.0 * fingertip_radius / stiffness ** (2.0 * gamma))


def contact_radius(normal_force: float, fingertip_radius: float, stiffness: float,
                   exponent: float) -> float:
    """a_c = alpha_c f_n^gamma (eq. 26) [m]."""
    gamma = 1.0 / (2.0 * exponent)
    return (contact_radius_coefficient(fingertip_radius, stiffness, exponent)
            * normal_force ** gamma)


def moment_friction_coefficient(mu: float, shape_constant: float, fingertip_radius: float,
                                stiffness: float, exponent: float) -> float:
    """mu_m = alpha_i alpha_ci mu (eq. 27), the moment limit being mu_m f_n^(1 + gamma)."""
    return shape_constant * contact_radius_coefficient(fingertip_radius, stiffness, exponent) * mu


def linearised_moment_limit(mu_m: float, exponent: float, max_force: float) -> tuple[float, float]:
    """
    (mu_mm, xi_0): mu_mm (f_n - xi_0) is the tangent of mu_m f_n^(1 + gamma) at xi / 2 (Fig. 3).

    mu_mm = mu_m (1 + gamma) (xi / 2)^gamma and xi_0 = xi gamma / (2 (1 + gamma)).
    """
    gamma = 1.0 / (2.0 * exponent)
    half = 0.5 * max_force
    return mu_m * (1.0 + gamma) * half ** gamma, max_force * gamma / (2.0 * (1.0 + gamma))


def friction_polyhedron(mu: float, mu_mm: float, max_force: float, xi_0: float,
                        tangential_segments: int = 8, moment_segments: int = 9) -> np.ndarray:
    """
    Return the ``L (K - 1) + 3`` vertices (eqs. 29-31) in contact coordinates (f_n, f_t1, f_t2, m).

    Order: kappa = 0, then kappa = 1..K-1 with k = 1..L each, then kappa = K, then xi_0 n (eq. 31).
    """
    L, K = int(tangential_segments), int(moment_segments)
    if L < 3 or K < 2:
        raise ValueError(f'need L >= 3 and K >= 2, got L={L}, K={K}')
    kappa = np.concatenate(([0], np.repeat(np.arange(1, K), L), [K]))
    k = np.concatenate(([1], np.tile(np.arange(1, L + 1), K - 1), [1]))
    s, c = np.sin(math.pi * kappa / K), np.cos(math.pi * kappa / K)
    top = np.column_stack((np.full(kappa.shape, max_force),
                           mu * max_force * np.cos(2 * math.pi * k / L) * s,
                           mu * max_force * np.sin(2 * math.pi * k / L) * s,
                           mu_mm * (max_force - xi_0) * c))
    return np.vstack((top, [[xi_0, 0.0, 0.0, 0.0]]))


def contact_wrench_basis(contact: SoftContact, object_position) -> np.ndarray:
    """G_oi (6 x 4): object wrench [f; (p_ci - p_o) x f + n m] of contact (f_n, f_t1, f_t2, m)."""
    lever = contact.position - np.asarray(object_position, dtype=float)
    n, t1, t2 = contact.normal, contact.tangent, contact.binormal
    forces = np.column_stack((n, t1, t2, np.zeros(3)))
    moments = np.column_stack((np.cross(lever, n), np.cross(lever, t1), np.cross(lever, t2), n))
    return np.vstack((forces, moments))


@dataclass(frozen=True)
class FrictionModel:
    """
    Parameters of the soft-finger friction set shared by the contacts (Table I for the paper).

    ``roughness_shear_product`` Q (1 - nu^2) tau_shearing [Pa] (eq. 24); ``shape_constant`` alpha_i
    of eq. 25; ``tangential_segments`` L and ``moment_segments`` K of eq. 29.
    """

    roughness_shear_product: float
    shape_constant: float = 0.6
    tangential_segments: int = 8
    moment_segments: int = 9


def object_wrench_vertices(contacts: Sequence[SoftContact], object_position,
                           friction: FrictionModel, young_modulus: float | Sequence[float],
                           max_forces: Sequence[float], moment_length: float) -> np.ndarray:
    """
    All contacts' vertices w_voik = M_fo G_oi w_vik in the object frame (eq. 32's point set).

    ``young_modulus`` E [Pa] of each fingertip (eq. 24), ``max_forces`` xi_i [N] (eq. 29);
    M_fo = diag(1, 1, 1, 1/rho, 1/rho, 1/rho) with ``moment_length`` rho [m], so that every
    coordinate is in newtons. Rows are grouped by contact, ``L (K - 1) + 3`` each.
    """
    moduli = np.broadcast_to(np.asarray(young_modulus, dtype=float), (len(contacts),))
    scale = np.array([1.0, 1.0, 1.0, 1.0 / moment_length,
                     1.0 / moment_length, 1.0 / moment_length])
    blocks = []
    for contact, modulus, xi in zip(contacts, moduli, max_forces, strict=True):
        mu = soft_friction_coefficient(friction.roughness_shear_product, modulus)
        mu_m = moment_friction_coefficient(mu, friction.shape_constant, contact.radius,
                                           contact.stiffness, contact.exponent)
        mu_mm, xi_0 = linearised_moment_limit(mu_m, contact.exponent, xi)
        local = friction_polyhedron(mu, mu_mm, xi, xi_0, friction.tangential_segments,
                                    friction.moment_segments)
        blocks.append(local @ (scale[:, None] * contact_wrench_basis(contact, object_position)).T)
    return np.vstack(blocks)


TORSION_LIMITED_RATIO = 0.2     # torsion extent / tangential extent below which (seed choice)


def torsion_ratio(points: np.ndarray, tangential_segments: int, moment_segments: int) -> float:
    """
    Smallest, over the contacts, of the torsion extent over the tangential extent (eqs. 29-31).

    Of :func:`object_wrench_vertices`' rows: the distance between the two moment poles over the
    diameter of the ring next to the equator (kappa = K // 2), in the M_fo-weighted wrench space.
    Small at light contacts, whose torsion limit mu_m f_n^(1 + gamma) vanishes faster than the
    tangential one mu f_n (eq. 27).
    """
    L, K = int(tangential_segments), int(moment_segments)
    per_contact = L * (K - 1) + 3
    ratios = []
    for block in np.asarray(points, dtype=float).reshape(-1, per_contact, points.shape[1]):
        ring = block[1 + (max(K // 2, 1) - 1) * L:][:L]
        diameter = 2.0 * float(np.linalg.norm(ring - ring.mean(axis=0), axis=1).max())
        torsion = float(np.linalg.norm(block[0] - block[1 + L * (K - 1)]))
        ratios.append(torsion / diameter if diameter > 0.0 else math.inf)
    return min(ratios)


def polyhedron_seed(tangential_segments: int, moment_segments: int, points: np.ndarray
                    ) -> np.ndarray:
    """
    Rows of :func:`object_wrench_vertices`' ``points`` that outline each contact's polyhedron.

    A start for :func:`wrench_index` that only affects its speed, never its result: both moment
    poles, xi_0 n and rings of vertices, chosen by :func:`torsion_ratio`. The rings next to the
    poles (kappa = 1 and K - 1) carry the torsion-limited facets, the equator ring
    (kappa = K // 2) the friction-limited ones. Below TORSION_LIMITED_RATIO (light contacts) the
    nearest facet is torsion-limited and its certificate needs nearly every vertex of the rings
    next to the poles: those, whole, for a two-finger grasp. Otherwise, and for three or more
    contacts (Table I, where whole rings were up to twice as slow), every other vertex of the
    three rings, staggered. On the bench's live states this choice halves I_f's median time
    against the three rings whole (docs/benchmarks.md).
    """
    L, K = int(tangential_segments), int(moment_segments)
    per_contact = L * (K - 1) + 3
    contacts = len(points) // per_contact
    if contacts == 2 and torsion_ratio(points, L, K) < TORSION_LIMITED_RATIO:
        rings = [1 + (kappa - 1) * L + np.arange(L) for kappa in (1, K - 1)]
    else:
        rings = [1 + (kappa - 1) * L + np.arange(first, L, 2)
                 for kappa, first in ((1, 0), (K - 1, 1), (max(K // 2, 1), 0))]
    local = np.unique(np.concatenate([[0, 1 + L * (K - 1), per_contact - 1], *rings]))
    return np.concatenate([local + i * per_contact for i in range(contacts)])


@dataclass(frozen=True)
class WrenchIndex:
    """
    I_f (eq. 35) [N in the M_fo-weighted wrench space] and what it means.

    ``force_closure`` is True when the origin is strictly inside the hull (I_f > 0).
    ``facet_normal`` is the unit normal of the nearest facet (the weakest wrench direction), None
    if there is none. ``degenerate`` says the wrenches span fewer than 6 dimensions (e.g. two point
    contacts cannot resist a torque about the line through them): the hull has no interior and
    I_f = 0.
    ``exact`` is True only when the reported facet was verified against every point: all of them
    lie on its inner side and it passes through the hull (its offset is the support function in
    its normal's direction), to ``VERIFY_RELATIVE_TOLERANCE`` of the wrench scale.
    """

    index: float
    force_closure: bool
    facet_normal: np.ndarray | None
    dimension: int
    degenerate: bool
    hull_points: int
    exact: bool = True

    @classmethod
    def empty(cls) -> 'WrenchIndex':
        """No contact: nothing can be balanced."""
        return cls(0.0, False, None, 0, True, 0)


DEGENERACY_RELATIVE_WIDTH = 1e-13   # a direction thinner than this x the wrench scale is flat
VERIFY_RELATIVE_TOLERANCE = 1e-12   # facet verification, relative to the wrench scale
# joggled facets this close (x scale) to the nearest are refined
JOGGLE_MARGIN = 1e-6
NEAREST_FACETS_REFINED = 64         # facets of hull(S) checked against every point per rebuild
# points this close (x scale) to a violated facet's support join S
SUPPORT_TIE = 1e-9
UNMERGED_TOLERANCE = 1e-12          # a point this far beyond an unmerged facet (unit-scaled set)
FULL_HULL_FRACTION = 0.85           # a subset past this fraction of the points: hull them all
SHRINK = 5e-10                      # the largest inward shrink of a point of S (relative)
SHRINK_PATTERNS = 3                 # shrink patterns tried before qhull's other options
CERTIFICATE_RELATIVE = 1e-9         # a shrunk hull's certificate: I_f to this fraction of itself
SHRUNK_VIOLATION = 1e-7             # a point this far (x scale) beyond a shrunk facet joins S


def wrench_scale(points: np.ndarray) -> float:
    """Max |coordinate| [N] of the point set: the scale every tolerance here is relative to."""
    return float(np.abs(points).max()) if points.size else 0.0


def _span_dimension(points: np.ndarray) -> int:
    """
    Directions in which the set is wider than DEGENERACY_RELATIVE_WIDTH x its wrench scale.

    The widths are the extents along the principal axes, so a genuinely force-closed state whose
    hull is thin (I_f ~ 1e-9 N on a 64 N scale) keeps its dimension; only a flatness at the level
    of rounding (~1e-16 relative) is a degeneracy.
    """
    if len(points) < 2:
        return 0
    centred = points - points.mean(axis=0)
    axes = np.linalg.svd(centred, full_matrices=False)[2]
    widths = np.ptp(centred @ axes.T, axis=0)
    return int(np.sum(widths > DEGENERACY_RELATIVE_WIDTH * wrench_scale(points)))


def _degenerate_or_none(points: np.ndarray) -> WrenchIndex | None:
    if len(points) == 0:
        return WrenchIndex.empty()
    dimension = _span_dimension(points)
    if dimension < points.shape[1]:
        return WrenchIndex(0.0, False, None, dimension, True, 0)
    return None


def _hull_facets(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """
    Return (unit normals, offsets, joggled) of the hull of ``points`` in their own coordinates.

    Qhull runs on an affine image of the points (an affine map keeps the facets), whose facets are
    mapped back. Unmerged ('Q0', :func:`_unmerged_hull`, several times faster) first, in three
    frames: the points as given (their exact zeros and symmetries keep qhull's coplanarity tests
    exact), centred, and in their principal axes scaled to unit extent (a thin set stops being
    near-degenerate for qhull); then as given with another initial simplex ('Qs') and in sorted
    order (each rescues about a third of the sets the others fail on). Then qhull's default
    options in the last frame; on a precision error, joggled input ('QJ'), whose facets belong to
    a perturbed set and must be refined (:func:`_refine_facet`) before they count.
    """
    from scipy.spatial import ConvexHull, QhullError   # here: the nodes start without scipy
    dimension, scale = points.shape[1], wrench_scale(points)
    centre = points.mean(axis=0)
    axes = np.linalg.svd(points - centre, full_matrices=False)[2]
    extent = np.ptp((points - centre) @ axes.T, axis=0)
    if not extent.min() > DEGENERACY_RELATIVE_WIDTH * scale:
        raise QhullError('the points are flat: no hull with an interior')
    given, identity, uniform = np.zeros(dimension), np.eye(dimension), np.full(dimension, scale)
    sorted_order = np.lexsort(points.T)
    attempts = ((given, identity, uniform, 'Q0', None), (centre, identity, uniform, 'Q0', None),
                (centre, axes, extent, 'Q0', None), (given, identity, uniform, 'Q0 Qs', None),
                (given, identity, uniform, 'Q0', sorted_order))
    hull, joggled = None, False
    for origin, basis, size, options, order in attempts:
        coordinates = (points - origin) @ basis.T / size
        hull = _unmerged_hull(coordinates if order is None else coordinates[order], options)
        if hull is not None:
            break
    if hull is None:
        try:
            hull = ConvexHull(coordinates)
        except QhullError:
            hull, joggled = ConvexHull(coordinates, qhull_options='QJ'), True
    normals = (hull.equations[:, :-1] / size) @ basis          # a_z . z + c = 0 in p
    offsets = normals @ origin - hull.equations[:, -1]
    norms = np.linalg.norm(normals, axis=1)
    return normals / norms[:, None], offsets / norms, joggled


def _unmerged_hull(coordinates: np.ndarray, options: str = 'Q0') -> ConvexHull | None:
    """
    Qhull without pre-merging (``options`` with 'Q0') of unit-scaled ``coordinates``, or None.

    Unmerged facets may be slightly non-convex where points are nearly coplanar; qhull raises on
    many such sets, and a hull with a point beyond any facet by more than UNMERGED_TOLERANCE is
    refused too. What is returned is qhull's closed surface of simplices with vertices in the set
    and every point on the inner side of each of them: the boundary of the hull, whose smallest
    offset the subset certificate of :func:`wrench_index` takes as I_f of the subset.
    """
    from scipy.spatial import ConvexHull, QhullError
    try:
        hull = ConvexHull(coordinates, qhull_options=options)
    except QhullError:
        return None
    for start in range(0, len(hull.equations), 2048):     # blocks: no 20 MB temporaries
        block = hull.equations[start:start + 2048]
        if ((block[:, :-1] @ coordinates.T).max(axis=1) + block[:, -1]).max() > UNMERGED_TOLERANCE:
            return None
    return hull


_SHRINK_CACHE: dict[tuple[int, int], np.ndarray] = {}


def _shrink_factors(count: int, pattern: int) -> np.ndarray:
    """Per-point factors in [1 - SHRINK, 1 - SHRINK / 2], the same for every (count, pattern)."""
    key = (count, pattern)
    if key not in _SHRINK_CACHE:
        generator = np.random.default_rng(1216 + pattern)
        _SHRINK_CACHE[key] = 1.0 - SHRINK * generator.uniform(0.5, 1.0, (count, 1))
    return _SHRINK_CACHE[key]


def _shrunk_facets(subset: np.ndarray, scale: float, centre: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """
    Return (unit normals, offsets) of hull(S'), S' the subset S shrunk towards ``centre``, or None.

    S' = {z + c_i (p_i - z)}: every point moved towards z (the origin if ``centre`` is None) by
    a factor c_i in [1 - SHRINK, 1), fixed per pattern. S' is generic, so unmerged qhull works
    where the exact coplanarities of S (the rings of the friction polyhedra, symmetric grasps)
    make it fail or need slow merging, and hull(S') lies inside hull(S) whenever z does (each
    point of S' is on the segment from z to p_i). Towards the origin, with the origin inside
    hull(S), hull(S') also contains (1 - SHRINK) hull(S) (in every direction u with h_S(u) > 0
    the point attaining it keeps at least that fraction), so (1 - SHRINK) I_f(S) <= I_f(S') <=
    I_f(S); towards another point z of hull(S) the gap is SHRINK (h_S(u) - u.z) at most.
    """
    coordinates = subset / scale
    inner = np.zeros(subset.shape[1]) if centre is None else centre / scale
    for pattern in range(SHRINK_PATTERNS):
        factors = _shrink_factors(len(subset), pattern)
        hull = _unmerged_hull(inner + (coordinates - inner) * factors)
        if hull is not None:
            return hull.equations[:, :-1], -hull.equations[:, -1] * scale
    return None


def _refine_facet(points: np.ndarray, normal: np.ndarray, tolerance: float
                  ) -> tuple[np.ndarray, float] | None:
    """
    Return the facet of hull(points) near ``normal``, fitted through the points that attain it.

    The points within ``delta`` of the support plane in direction ``normal`` are fitted by a
    hyperplane (the last singular vector of the centred set); it counts when they span a facet
    (rank d - 1), lie on it within ``tolerance`` and every point lies on its inner side. ``delta``
    shrinks until that holds; None if it never does.
    """
    dimension = points.shape[1]
    projection = points @ normal
    top = float(projection.max())
    for delta in (1e4, 1e2, 1.0, 1e-2) * np.array(tolerance) * 1e3:
        active = points[projection >= top - delta]
        if len(active) < dimension:
            continue
        centre = active.mean(axis=0)
        _, singular, axes = np.linalg.svd(active - centre, full_matrices=False)
        if singular[dimension - 2] <= tolerance:          # the points span less than a facet
            continue
        fitted = axes[dimension - 1] if axes[dimension - 1] @ normal > 0 else -axes[dimension - 1]
        offset = float(fitted @ centre)
        if (np.abs(active @ fitted - offset).max() <= tolerance
                and float((points @ fitted).max()) <= offset + tolerance):
            return fitted, offset
    return None


def _nearest_verified(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                      joggled: bool, tolerance: float) -> tuple[np.ndarray, float, bool]:
    """
    Return the nearest facet among (normals, offsets) after verification against all ``points``.

    As (normal, offset, verified). Unjoggled: the nearest facet, verified if no point is beyond
    it. Joggled: every facet within JOGGLE_MARGIN of the nearest is refined on the real points and
    the nearest refined one is taken.
    """
    nearest = int(np.argmin(offsets))
    if not joggled:
        support = float((points @ normals[nearest]).max())
        return normals[nearest], offsets[nearest], abs(support - offsets[nearest]) <= tolerance
    scale = wrench_scale(points)
    candidates = np.flatnonzero(offsets <= offsets[nearest] + JOGGLE_MARGIN * scale)
    best = None
    for normal in np.unique(np.round(normals[candidates], 9), axis=0):
        refined = _refine_facet(points, normal / np.linalg.norm(normal), tolerance)
        if refined is not None and (best is None or refined[1] < best[1]):
            best = refined
    if best is None:
        return normals[nearest], offsets[nearest], False
    return best[0], best[1], True


def _result(points: np.ndarray, normal: np.ndarray, offset: float, verified: bool,
            hull_points: int) -> WrenchIndex:
    index = float(offset)
    return WrenchIndex(index, index > 0.0, np.array(normal, dtype=float), points.shape[1], False,
                       hull_points, bool(verified))


def wrench_index_qhull(points: np.ndarray) -> WrenchIndex:
    """
    Eq. 35 from one hull of every point (the plain reference method), verified.

    The nearest facet is checked against every point; where qhull needs joggled input (a
    precision error on near-degenerate sets), the joggled facets near the nearest are refined on
    the real points (:func:`_nearest_verified`), so the reported facet bounds every point.
    """
    points = np.asarray(points, dtype=float)
    degenerate = _degenerate_or_none(points)
    if degenerate is not None:
        return degenerate
    tolerance = VERIFY_RELATIVE_TOLERANCE * wrench_scale(points)
    normals, offsets, joggled = _hull_facets(points)
    normal, offset, verified = _nearest_verified(points, normals, offsets, joggled, tolerance)
    return _result(points, normal, offset, verified, len(points))


def wrench_index(points: np.ndarray, seed: np.ndarray | None = None) -> WrenchIndex:
    """
    Eq. 35, equal to :func:`wrench_index_qhull` but from the hull of a subset (fast).

    Cutting planes: take a subset S (``seed`` indices plus the extreme points along the coordinate
    axes), hull it, and test its ``NEAREST_FACETS_REFINED`` nearest facets against every point;
    the points that attain the support of a violated facet (to ``SUPPORT_TIE``, so that all of a
    symmetric grasp's tied vertices come at once) join S, and S is hulled again. hull(S) lies
    inside the full hull, so I_f(S) <= I_f, and a facet of hull(S) with no point beyond it is a
    facet of the full hull: once the nearest one is, I_f(S) = I_f.

    Each round hulls S shrunk (:func:`_shrunk_facets`, always unmerged, so the exact
    coplanarities of the polyhedra's rings cost no failed or merged hull): towards the centroid
    of S until the origin is found inside hull(S'), towards the origin from then on
    (:func:`_hull_facets` of S only where every shrink pattern fails). hull(S') lies inside the
    full hull, so with the origin inside it the smallest offset b' of hull(S') bounds I_f from
    below; the facet of the full hull fitted through the points that attain the support in the
    direction of its nearest facet (:func:`_refine_facet`, checked against every point) bounds
    it from above with its offset b, and b is reported once b - b' <= CERTIFICATE_RELATIVE b':
    I_f to 1e-9 of itself, from a facet of the full hull. (Shrunk towards the centroid the gap
    may exceed that; the next round shrinks towards the origin, by SHRINK b at most.) With the
    origin outside hull(S'), a linear programme decides whether it is inside the full hull; if
    not, there is no force closure and eq. 35's value depends on every facet. The full hull
    (verified, :func:`wrench_index_qhull`) is used then, and when S outgrows
    ``FULL_HULL_FRACTION`` of the points with the origin outside hull(S) or no certificate is
    reached.
    """
    from scipy.spatial import QhullError
    points = np.asarray(points, dtype=float)
    degenerate = _degenerate_or_none(points)
    if degenerate is not None:
        return degenerate
    count, dimension = points.shape
    scale = wrench_scale(points)
    tolerance = VERIFY_RELATIVE_TOLERANCE * scale
    chosen = np.zeros(count, dtype=bool)
    axes = np.vstack((np.eye(dimension), -np.eye(dimension)))
    chosen[np.argmax(points @ axes.T, axis=0)] = True
    if seed is not None:
        chosen[np.asarray(seed)] = True
    origin_inside, origin_tested = False, False
    while True:
        if chosen.sum() > FULL_HULL_FRACTION * count:
            if not origin_inside:
                break
            chosen[:] = True
        subset = points[chosen]
        facets = _shrunk_facets(subset, scale, None if origin_inside else subset.mean(axis=0))
        shrunk, joggled = facets is not None, False
        towards_origin = shrunk and origin_inside
        if shrunk:
            normals, offsets = facets
        else:
            try:
                normals, offsets, joggled = _hull_facets(subset)
            except QhullError:               # the subset is flat: grow it
                missing = np.flatnonzero(~chosen)
                chosen[missing[: max(dimension + 1, missing.size // 4)]] = True
                continue
        closest = float(offsets.min())
        if closest <= 0.0:
            if not (origin_tested or _origin_in_hull(points)):
                break                        # no force closure: eq. 35 needs every facet
            origin_tested = True
            nearest = np.flatnonzero(offsets <= 0.0)   # all facets the origin is beyond
        else:
            origin_inside = True
            nearest = np.argpartition(offsets, min(NEAREST_FACETS_REFINED, len(offsets)) - 1
                                      )[:NEAREST_FACETS_REFINED]
        nearest = nearest[np.argsort(offsets[nearest])]
        excess = points @ normals[nearest].T - offsets[nearest]
        threshold = tolerance
        if shrunk:          # S lies up to SHRINK |p - z| beyond hull(S'), its facets tilted
            excess[chosen] = -np.inf
            threshold = SHRUNK_VIOLATION * scale
        if closest > 0.0 and excess[:, 0].max() <= threshold:
            if shrunk:
                refined = _refine_facet(points, normals[nearest[0]], tolerance)
                if refined is not None and refined[1] - closest <= max(
                        tolerance, CERTIFICATE_RELATIVE * closest):
                    return _result(points, refined[0], refined[1], True, int(chosen.sum()))
            else:
                normal, offset, verified = _nearest_verified(points, normals, offsets, joggled,
                                                             tolerance)
                if verified:
                    return _result(points, normal, offset, True, int(chosen.sum()))
        beyond = excess[:, excess.max(axis=0) > threshold]
        beyond[chosen] = -np.inf
        attaining = beyond >= beyond.max(axis=0) - SUPPORT_TIE * scale
        new = np.flatnonzero((attaining & (beyond > threshold)).any(axis=1))
        if new.size == 0:
            if origin_inside and shrunk and not towards_origin:
                continue         # certify with S shrunk towards the origin, now inside it
            break                # no point to add (qhull's precision): hull all
        chosen[new] = True
    return wrench_index_qhull(points)


def _origin_in_hull(points: np.ndarray) -> bool:
    """Whether a convex combination of ``points`` is the origin (a linear programme)."""
    from scipy.optimize import linprog
    count = len(points)
    result = linprog(np.zeros(count), A_eq=np.vstack((points.T, np.ones(count))),
                     b_eq=np.r_[np.zeros(points.shape[1]), 1.0], bounds=(0, None),
                     method='highs')
    return result.status != 2


def support_function(points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """H(u) = max_v u.v of the hull of ``points`` for every row u of ``directions``."""
    return (np.asarray(points, float) @ np.asarray(directions, float).T).max(axis=0)


def minkowski_wrench_bounds(contact_points: Sequence[np.ndarray], directions: np.ndarray
                            ) -> tuple[float, float]:
    """
    Lower and upper bounds of I_f for eq. 33, the Minkowski sum of the contacts' polyhedra.

    The sum has ``l^n`` vertices, too many for a hull in 6-D, but its support function is the sum
    of the contacts' ones. Upper bound: ``min_u h(u)`` over the unit ``directions``. Lower bound:
    the radial extent ``rho(e)`` of the sum along each +-axis e (a linear programme over the convex
    weights of each contact, eqs. 29-31) gives an inscribed cross-polytope, whose inscribed radius
    ``1 / sqrt(sum_j 1 / min(rho(+e_j), rho(-e_j))^2)`` bounds I_f from below (0 if any rho <= 0).
    """
    directions = np.asarray(directions, dtype=float)
    directions = directions / np.linalg.norm(directions, axis=1)[:, None]
    upper = float(sum(support_function(p, directions) for p in contact_points).min())
    dimension = contact_points[0].shape[1]
    radial = []
    for axis in np.vstack((np.eye(dimension), -np.eye(dimension))):
        radial.append(_minkowski_radial_extent(contact_points, axis))
    radial = np.minimum(radial[:dimension], radial[dimension:])
    lower = 0.0 if np.any(radial <= 0.0) else float(1.0 / math.sqrt(np.sum(1.0 / radial ** 2)))
    return lower, upper


def _minkowski_radial_extent(contact_points: Sequence[np.ndarray], direction: np.ndarray) -> float:
    """Max t such that t u = sum_i sum_k lambda_ik v_ik, sum_k lambda_ik = 1, lambda >= 0 (LP)."""
    from scipy.optimize import linprog
    dimension = len(direction)
    counts = [len(p) for p in contact_points]
    n_lambda = sum(counts)
    cost = np.zeros(n_lambda + 1)
    cost[-1] = -1.0
    equality = np.zeros((dimension + len(counts), n_lambda + 1))
    equality[:dimension, :n_lambda] = np.vstack(contact_points).T
    equality[:dimension, -1] = -direction
    start = 0
    for row, count in enumerate(counts):
        equality[dimension + row, start:start + count] = 1.0
        start += count
    rhs = np.concatenate((np.zeros(dimension), np.ones(len(counts))))
    bounds = [(0, None)] * n_lambda + [(None, None)]
    result = linprog(cost, A_eq=equality, b_eq=rhs, bounds=bounds, method='highs')
    return float(-result.fun) if result.status == 0 else 0.0
