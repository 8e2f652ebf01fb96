# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
OrientationPlanner: inverse accuracy, branch following, the reachable range and refusals.

Inverse accuracy is checked against the forward solver and an independent 2-D minimisation of
eq. 27.
"""
import math
import re

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import brentq, minimize
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         TwoFingerGripper)
from softfinger_ros.core.orientation_planner import (continued_path, DELIVERY_ALLOWANCE, DIVERGED,
                                                     EXECUTING, OrientationPlanner, Plan,
                                                     PlanExecution, PlanRefused, REACHED,
                                                     trajectory_times)
from softfinger_ros.core.paper_parameters import paper_gripper


GRIPPERS = {
    'paper': paper_gripper(),
    # stiffer, smaller tips on longer fingers; the tips press into the object at zero angles
    'long fingers': TwoFingerGripper(HemisphericalFingertip(0.015, 1.0e6), finger_length=0.080,
                                     finger_spacing=0.076, object_width=0.050,
                                     object_offset=(0.02, 0.004)),
    # softer, small tips, a gap to close before contact
    'small soft': TwoFingerGripper(HemisphericalFingertip(0.010, 0.1e6), finger_length=0.040,
                                   finger_spacing=0.044, object_width=0.020),
}
FORCE = {'paper': 30.0, 'long fingers': 40.0, 'small soft': 3.0}


def minimise_eq27(gripper, theta_r, theta_l):
    """
    Return (theta_obj, F) by direct minimisation of eq. 27 over (d_r, theta_obj).

    Started from the symmetric guess theta_obj = 0, d_r = D/2: nothing of the solver's
    reduction is used.
    """
    d0 = float(gripper.total_displacement(0.0, theta_r, theta_l)) / 2
    scale = np.array([1e-3, 1e-2])          # mm-ish and 10 mrad-ish unknowns

    def energy(x):
        d_r, th = x * scale
        return float(gripper.total_energy(d_r, th, theta_r, theta_l))

    x = np.array([d0, 0.0]) / scale
    for method in ('Nelder-Mead', 'BFGS'):
        res = minimize(energy, x, method=method,
                       options=({'xatol': 1e-12, 'fatol': 0.0, 'maxiter': 20000}
                                if method == 'Nelder-Mead' else {'gtol': 1e-14}))
        x = res.x
    d_r, th = x * scale
    return th, float(gripper.fingertip.normal_force(d_r, th - theta_r))


@pytest.fixture(scope='module', params=sorted(GRIPPERS))
def grasped(request):
    """(name, gripper, planner, plan of the grasp from open fingers to its force)."""
    gripper = GRIPPERS[request.param]
    planner = OrientationPlanner(gripper)
    opening = {'paper': -0.05, 'long fingers': -0.1, 'small soft': 0.0}[request.param]
    return (request.param, gripper, planner,
            planner.plan(opening, opening, None, FORCE[request.param]))


def test_grasp_from_open_fingers_closes_symmetrically_to_the_force(grasped):
    name, gripper, _, plan = grasped
    assert plan.states[0].status is GraspStatus.NO_CONTACT
    final = plan.final
    assert final.theta_obj == pytest.approx(0.0, abs=1e-9)
    assert final.force_r == pytest.approx(FORCE[name], rel=1e-6)
    assert plan.angles[-1][0] == pytest.approx(plan.angles[-1][1], abs=1e-9)
    if name == 'paper':
        # hand-derived: symmetric closing by c gives D = 2 L sin c, F = pi E D^2 / (2 cos c)^2
        c = plan.angles[-1][0]
        tip = gripper.fingertip
        D = 2 * gripper.finger_length * math.sin(c)
        assert math.pi * tip.young_modulus * D ** 2 / \
            (2 * math.cos(c)) ** 2 == pytest.approx(30.0, rel=1e-9)


def test_inverse_accuracy_over_random_goals(grasped):
    name, gripper, planner, grasp = grasped
    q0, s0 = grasp.angles[-1], grasp.final
    rng = np.random.default_rng(8)
    for force in FORCE[name] * rng.uniform(0.7, 1.2, 4):
        low, high = planner.reachable_orientations(*q0, force, theta_obj_seed=s0.theta_obj)
        assert low < -math.radians(0.3) and high > math.radians(0.3)
        goal = rng.uniform(low, high)
        plan = planner.plan(*q0, goal, force, theta_obj_seed=s0.theta_obj)
        final_angles = plan.angles[-1]
        fresh = QuasiStaticSolver(gripper).solve(*final_angles)     # from first contact
        assert fresh.status is GraspStatus.OK
        assert math.degrees(abs(fresh.theta_obj - goal)) < 1e-4
        assert fresh.force_r == pytest.approx(force, rel=1e-3)
        theta_2d, force_2d = minimise_eq27(gripper, *final_angles)
        assert math.degrees(abs(theta_2d - goal)) < 1e-4
        assert force_2d == pytest.approx(force, rel=1e-3)


def test_plan_follows_one_branch_in_small_steps(grasped):
    _, gripper, planner, grasp = grasped
    q0, s0 = grasp.angles[-1], grasp.final
    max_step = math.radians(0.3)
    plan = planner.plan(*q0,
                        math.radians(0.8) if grasped[0] != 'small soft' else math.radians(0.3),
                        max_step=max_step, theta_obj_seed=s0.theta_obj)
    assert np.abs(np.diff(plan.angles, axis=0)).max() <= max_step + planner.min_motion
    tracker = QuasiStaticSolver(gripper)
    tracker.solve(*q0)
    for angles, predicted in zip(plan.angles[1:], plan.states[1:]):
        state = tracker.solve(*angles)              # what the gripper will follow
        assert state.status is GraspStatus.OK
        assert state.theta_obj == pytest.approx(predicted.theta_obj, abs=1e-12)
    thetas = np.array([s.theta_obj for s in plan.states])
    assert np.abs(np.diff(thetas)).max() < math.radians(0.1)     # no jump between minima


def test_paper_gripper_range_and_rotation_against_the_fingers():
    planner = OrientationPlanner(paper_gripper())
    grasp = planner.plan(0.0, 0.0, None, 49.0)
    c = grasp.angles[-1][0]
    low, high = planner.reachable_orientations(c, c, None)
    # docs/model.md, "Manipulation range": +-2.57 deg at 49 N; symmetric by the mirror symmetry
    assert math.degrees(high) == pytest.approx(2.57, abs=0.005)
    assert low == pytest.approx(-high, abs=1e-5)
    # the range ends where the leading fingertip's face reaches the tilt limit: just inside the
    # tracked state is OK with almost no tilt margin left (the swing keeps >= 0.24 rad), just
    # beyond the goal is refused
    plan = planner.plan(c, c, high - 1e-5)
    final = plan.final
    assert final.status is GraspStatus.OK
    _, tilt_margin = paper_gripper().fingertip.validity_margin(
        np.array([final.d_r, final.d_l]),
        np.array([final.theta_obj - final.theta_r, final.theta_obj + final.theta_l]))
    assert 0.0 < tilt_margin.min() < 1e-3
    with pytest.raises(PlanRefused, match='outside the reachable range'):
        planner.plan(c, c, high + 1e-4)
    # rotating the fingers counter-clockwise (s > 0: theta_r up, theta_l down) turns the object
    # clockwise, about -0.07 deg per deg of s at 49 N (docs/model.md, "Manipulation range")
    plan = planner.plan(c, c, math.radians(-1.0))
    s = 0.5 * (plan.angles[-1][0] - plan.angles[-1][1])
    assert s > 0
    assert -1.0 / math.degrees(s) == pytest.approx(-0.07, abs=0.005)
    # and -1.41 deg at s = 20 deg, the swing's (28 deg, -12 deg) tracked from (8 deg, 8 deg)
    solver = QuasiStaticSolver(paper_gripper())
    for k in range(41):
        state = solver.solve(math.radians(8.0 + 0.5 * k), math.radians(8.0 - 0.5 * k))
    assert math.degrees(state.theta_obj) == pytest.approx(-1.41, abs=0.005)


@pytest.mark.parametrize('force, closing, reach, right, left', [
    (10.0, 3.63, 1.58, -62.9, 70.0), (30.0, 6.27, 2.35, -43.9, 56.3),
    (49.0, 7.99, 2.57, -32.1, 48.0), (100.0, 11.35, 2.25, -10.9, 33.6)])
def test_the_documented_range_table(force, closing, reach, right, left):
    """docs/manipulation.md, "What it cannot do": each row at the table's precision."""
    planner = OrientationPlanner(paper_gripper())
    c = planner.plan(0.0, 0.0, None, force).angles[-1][0]
    assert math.degrees(c) == pytest.approx(closing, abs=0.005)
    low, high = planner.reachable_orientations(c, c, None)
    assert (math.degrees(low), math.degrees(high)) == pytest.approx((-reach, reach), abs=0.005)
    end = planner.plan(c, c, high).angles[-1]
    assert tuple(np.degrees(end)) == pytest.approx((right, left), abs=0.05)


def test_the_documented_numbers_at_30_n():
    """
    docs/manipulation.md and docs/errors.md at 30 N.

    The range +-2.349 deg, -0.055 deg of theta_obj per degree of s, and the largest force of the
    model, 214.1 N, against a hand derivation: closing both fingers by c keeps theta_obj = 0 and
    d = L sin c (2a + W_obj = W_fi); the force is largest where the tilt c reaches the limit
    atan((a - d) / sqrt(2ad - d^2)) (docs/model.md, "Validity domain"), and is
    F = pi E (2d)^2 / (2 cos c)^2 there (eqs. 25-28).
    """
    gripper = paper_gripper()
    planner = OrientationPlanner(gripper)
    q = planner.plan(0.0, 0.0, None, 30.0).angles[-1]
    low, high = planner.reachable_orientations(*q, None)
    assert (math.degrees(low), math.degrees(high)) == pytest.approx((-2.349, 2.349), abs=0.0005)
    plan = planner.plan(*q, math.radians(-1.0))
    s = 0.5 * (plan.angles[-1][0] - plan.angles[-1][1])
    assert -1.0 / math.degrees(s) == pytest.approx(-0.055, abs=0.0005)
    a, length = gripper.fingertip.radius, gripper.finger_length
    assert 2 * a + gripper.object_width == pytest.approx(gripper.finger_spacing, abs=1e-15)

    def beyond_the_tilt_limit(c):
        d = length * math.sin(c)
        return c - math.atan((a - d) / math.sqrt(2 * a * d - d * d))
    c = brentq(beyond_the_tilt_limit, 1e-3, 0.5, xtol=1e-14)
    largest = (math.pi * gripper.fingertip.young_modulus * (2 * length * math.sin(c)) ** 2
               / (2 * math.cos(c)) ** 2)
    assert largest == pytest.approx(214.1, abs=0.05)
    with pytest.raises(PlanRefused) as refused:
        planner.plan(*q, None, 1e5)
    printed = re.search(r'at most ([0-9.]+) N at theta_obj = [+-]0\.000 deg', refused.value.reason)
    assert printed and float(printed[1]) == pytest.approx(largest, abs=0.05)


def test_refusals_are_one_line_reasons_with_the_range():
    planner = OrientationPlanner(paper_gripper())
    grasp = planner.plan(0.0, 0.0, None, 30.0)
    q = grasp.angles[-1]
    with pytest.raises(PlanRefused) as refused:
        planner.plan(*q, math.radians(10.0))
    low, high = refused.value.reachable
    assert low < 0 < high
    reason = refused.value.reason
    assert '\n' not in reason and '+10.000 deg' in reason
    assert "beyond it a fingertip leaves the model's validity domain" in reason
    assert not any(f'({status.value})' in reason for status in GraspStatus)   # no internal tags
    assert f'[{math.degrees(low):+.3f}, {math.degrees(high):+.3f}] deg' in reason
    for goal, force, text in ((math.nan, None, 'finite angle'), (None, 0.0, '> 0 N'),
                              (None, -3.0, '> 0 N'), (None, math.inf, '> 0 N'),
                              (None, 1e5, 'out of reach from this grasp: at most .* N at '
                               'theta_obj = [+-]0.000 deg; above that a fingertip leaves the '
                               "model's validity domain")):
        with pytest.raises(PlanRefused, match=text) as refused:
            planner.plan(*q, goal, force)
        assert refused.value.reachable == pytest.approx((low, high), abs=1e-12)   # at 30 N
        assert (f'reachable now: [{math.degrees(low):+.3f}, {math.degrees(high):+.3f}] deg '
                'at 30 N' in refused.value.reason and '\n' not in refused.value.reason)
    with pytest.raises(PlanRefused,
                       match='no contact and no force goal.*no reachable orientation'):
        planner.plan(-0.1, -0.1, 0.0)


def test_goal_at_the_current_state_is_an_empty_plan():
    planner = OrientationPlanner(paper_gripper())
    q = planner.plan(0.0, 0.0, None, 30.0).angles[-1]
    plan = planner.plan(*q, 0.0, 30.0)
    assert len(plan.angles) == 1 and plan.final.force_r == pytest.approx(30.0, rel=1e-9)


def _execution(plan, max_joint_velocity, start=100.0, tolerance=0.01, timeout=0.5):
    """Return the execution of ``plan`` from its start, timed without the delivery allowance."""
    angles, seeds = continued_path(plan)
    times = trajectory_times(angles, max_joint_velocity, allowance=0.0)
    return PlanExecution(angles, times, seeds, start, tolerance, timeout, settle=0.0)


def test_trajectory_times_keep_every_joint_within_the_velocity_limit():
    planner = OrientationPlanner(paper_gripper())
    plan = planner.plan(0.0, 0.0, None, 30.0)
    times = trajectory_times(plan.angles, 0.05)
    steps = np.abs(np.diff(plan.angles, axis=0)).max(axis=1)
    assert times[0] == 0.0 and np.all(np.diff(times) >= steps / 0.05 - 1e-15)
    # the first point comes the delivery allowance later, the others as the limit allows
    assert times[1] == pytest.approx(steps[0] / 0.05 + DELIVERY_ALLOWANCE, abs=1.5e-9)   # ns
    assert np.abs(times * 1e9 - np.round(times * 1e9)).max() < 1e-3   # whole ns, as messages hold
    # both joints close by c: at least c / 0.05 s, hardly more (Newton's tail moves back a little)
    c = plan.angles[-1][0] - plan.angles[0][0]
    assert (c / 0.05 + DELIVERY_ALLOWANCE) * (1 - 1e-9) <= times[-1] < (
        c / 0.05 * 1.001 + DELIVERY_ALLOWANCE)


def test_execution_is_reached_when_followed_and_diverged_when_stuck():
    planner = OrientationPlanner(paper_gripper())
    plan = planner.plan(0.0, 0.0, None, 30.0)
    followed = _execution(plan, 0.05)           # about 2.2 s
    times = followed.times

    def on_plan(t):          # where a driver that follows the plan is at time t
        return np.array([np.interp(t - 100.0, times, plan.angles[:, j]) for j in (0, 1)])

    # every probe in time below is 0.01 s or more from the boundary it tests (0, the timeout)
    for t in np.linspace(100.0, 100.0 + times[-1], 50)[:-1]:
        assert followed.update(on_plan(t), t) == EXECUTING
        assert followed.joint_error < 1e-12
        assert followed.commanded(t) == pytest.approx(on_plan(t), abs=1e-15)
    assert followed.update(plan.angles[-1], 100.0 + times[-1] - 0.01) == EXECUTING   # too early
    assert followed.update(plan.angles[-1], 100.0 + times[-1] + 0.01) == REACHED
    # with the delivery allowance: reached only once the trajectory is over even if it came late
    settled = PlanExecution(followed.angles, times, followed.seeds, 100.0, 0.01, 0.5)
    assert settled.settle == DELIVERY_ALLOWANCE
    assert settled.update(plan.angles[-1], 100.0 + times[-1] + 0.9 * DELIVERY_ALLOWANCE) \
        == EXECUTING
    assert settled.update(plan.angles[-1], 100.0 + times[-1] + 1.1 * DELIVERY_ALLOWANCE) \
        == REACHED
    # a driver 0.3 s late is on the path all the time: it follows, and reaches the end late
    late = _execution(plan, 0.05)
    for t in [*np.linspace(100.0, 100.0 + times[-1], 60), 100.05 + times[-1]]:
        assert late.update(on_plan(t - 0.3), t) == EXECUTING     # 0.0125 rad short at the end
    assert late.update(plan.angles[-1], 100.4 + times[-1]) == REACHED
    # a driver that stays where it is: on the path (its start), but it does not move while the
    # plan moves 0.025 rad away in the timeout: diverged when the timeout is over, not later
    stuck = _execution(plan, 0.05)
    start = plan.angles[0]
    assert stuck.update(start, 100.0) == EXECUTING
    assert stuck.update(start, 100.49) == EXECUTING
    assert stuck.update(start, 100.51) == DIVERGED
    assert 'the joints stopped: they have not moved for 0.51 s' in stuck.reason
    # one that follows, then stops half way: diverged a timeout after it stopped
    halted = _execution(plan, 0.05)
    for t in np.arange(100.0, 101.0, 0.01):
        assert halted.update(on_plan(t), t) == EXECUTING
    stop = on_plan(101.0)
    assert halted.update(stop, 101.0) == EXECUTING
    assert halted.update(stop, 101.3) == EXECUTING
    assert halted.update(stop, 101.51) == DIVERGED and 'stopped' in halted.reason
    # a driver off the path: diverged after the timeout, unless it comes back in time
    off = start + np.array([0.05, -0.05])
    away = _execution(plan, 0.05)
    assert away.update(on_plan(100.05), 100.05) == EXECUTING       # on the path: joined
    assert away.update(
        off, 100.1) == EXECUTING and away.joint_error == pytest.approx(0.05, rel=0.2)
    assert away.update(on_plan(100.4), 100.4) == EXECUTING         # back: the clock restarts
    assert away.update(off, 100.7) == EXECUTING
    assert away.update(off, 101.21) == DIVERGED and 'off its path' in away.reason
    end = 100.0 + times[-1]
    never = _execution(plan, 0.05)                  # never joins the path
    assert never.update(off, end + 0.49) == EXECUTING
    assert never.update(off, end + 0.51) == DIVERGED and 'still' in never.reason
    assert away.silent(last_input=100.0, now=100.51) == DIVERGED
    assert 'no joint states for 0.51 s' in away.reason
    assert away.silent(last_input=100.0, now=100.49) == EXECUTING


def _tilt_margins(gripper, state):
    """Return each fingertip's margin [rad] to the tilt limit of docs/model.md, by hand."""
    a = gripper.fingertip.radius
    margins = []
    for d, phi in ((state.d_r, state.theta_obj - state.theta_r),
                   (state.d_l, state.theta_obj + state.theta_l)):
        margins.append(math.atan2(a - d, math.sqrt(2 * a * d - d * d)) - abs(phi))
    return margins


def test_force_goal_below_the_smallest_reachable_force_says_at_least():
    gripper = paper_gripper()
    planner = OrientationPlanner(gripper)
    grasp = planner.plan(0.0, 0.0, None, 30.0)
    turned = planner.plan(*grasp.angles[-1], math.radians(1.0),
                          theta_obj_seed=grasp.final.theta_obj)
    q, seed = turned.angles[-1], turned.final.theta_obj
    with pytest.raises(PlanRefused) as refused:
        planner.plan(*q, None, 0.01, theta_obj_seed=seed)
    reason = refused.value.reason
    found = re.search(r'force goal 0\.01 N out of reach from this grasp: at least ([0-9.]+) N at '
                      r'theta_obj = \+1\.000 deg; below that a fingertip leaves the model', reason)
    assert found, reason
    assert 'at most' not in reason
    smallest = float(found.group(1))
    assert 0.01 < smallest < 30.0
    # the bound is the validity domain, as the reason says: just above it the plan holds, with a
    # fingertip's tilt margin (from the closed-form tilt limit, not the solver's flag) about 0
    # (the bound is printed to 4 digits: 5e-4 above it is above the bound itself)
    near = planner.plan(*q, None, smallest * 1.0005, theta_obj_seed=seed)
    assert near.final.force_r == pytest.approx(smallest * 1.0005, rel=1e-6)
    assert near.final.theta_obj == pytest.approx(math.radians(1.0), abs=1e-9)
    assert 0.0 <= min(_tilt_margins(gripper, near.final)) < 3e-3
    assert min(_tilt_margins(gripper, turned.final)) > 0.1           # at 30 N, far from it
    with pytest.raises(PlanRefused, match='at least'):
        planner.plan(*q, None, smallest * 0.99, theta_obj_seed=seed)


@pytest.mark.parametrize('limits', [(-0.35, 0.35), (-0.2, 0.3)])
def test_planner_and_its_reachable_range_honour_the_joint_limits(limits):
    low_limit, high_limit = limits
    free = OrientationPlanner(paper_gripper())
    bounded = OrientationPlanner(paper_gripper(), limits)
    grasp = bounded.plan(0.0, 0.0, None, 30.0)
    q, seed = grasp.angles[-1], grasp.final.theta_obj
    free_range = free.reachable_orientations(*q, None, theta_obj_seed=seed)
    low, high = bounded.reachable_orientations(*q, None, theta_obj_seed=seed)
    assert free_range[0] < low < 0.0 < high < free_range[1]      # the limits cut the range
    for end in (low, high):
        plan = bounded.plan(*q, end, theta_obj_seed=seed)
        assert plan.angles.min() >= low_limit and plan.angles.max() <= high_limit
        # at each end of the range a joint is at its limit: that is what ended it
        to_limit = min(abs(plan.angles[-1] - high_limit).min(),
                       abs(plan.angles[-1] - low_limit).min())
        assert to_limit < 1e-4
    with pytest.raises(PlanRefused, match=r'beyond it a finger passes m(ax|in)_angle'):
        bounded.plan(*q, math.radians(2.0), theta_obj_seed=seed)
    # the fingertips touch the object at 0 rad and hold 30 N at 0.109 rad: a max_angle of
    # 0.05 rad lets them touch but not squeeze that hard, one of -0.2 rad not even touch
    with pytest.raises(PlanRefused, match='at most .* N .*above that a finger passes max_angle '
                                          '= 0.05 rad'):
        OrientationPlanner(paper_gripper(), (-0.5, 0.05)).plan(-0.1, -0.1, None, 30.0)
    with pytest.raises(PlanRefused, match='never touches it within max_angle = -0.2 rad'):
        OrientationPlanner(paper_gripper(), (-0.5, -0.2)).plan(-0.45, -0.45, None, 30.0)


# -- the trajectory a driver is sent, for any previous trajectory and any timing ---------------
V_MAX = 0.5
polylines = st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)), min_size=1,
                     max_size=6)


def _plan_of(points, theta0=0.0):
    angles = np.array(points, float)
    states = tuple(GraspState(float(a[0]), float(a[1]), GraspStatus.OK, theta_obj=theta0 + k)
                   for k, a in enumerate(angles))
    return Plan(angles, states, 0.0, 1.0)


def _speeds(points, times):
    """Return the largest joint speed of each segment of a piecewise-linear trajectory [rad/s]."""
    points, times = np.asarray(points, float), np.asarray(times, float)
    return np.abs(np.diff(points, axis=0)).max(axis=1) / np.diff(times)


@settings(max_examples=300, deadline=None)
@given(old=polylines, new=polylines, sent=st.floats(-0.5, 3.0), ahead=st.floats(-1.0, 1.0),
       delay=st.floats(0.0, DELIVERY_ALLOWANCE))
def test_a_pre_empting_trajectory_starts_where_the_driver_is_commanded(old, new, sent, ahead,
                                                                       delay):
    old_plan = _plan_of([(0.0, 0.0), *old])
    angles, seeds = continued_path(old_plan)
    previous = PlanExecution(angles, trajectory_times(angles, V_MAX), seeds, 0.0, 0.02, 1.0)
    plan_start = max(0.0, sent + ahead)      # planned from there, sent at ``sent``
    start = previous.commanded(plan_start)
    path, path_seeds = continued_path(_plan_of([start, *new], 10.0), previous, sent, plan_start)
    times = trajectory_times(path, V_MAX)
    assert np.all(np.isfinite(path)) and np.all(np.diff(times) > 0)
    assert path[0] == pytest.approx(previous.commanded(sent), abs=1e-12)
    # the new trajectory goes through the old one's points back or forth to the plan's start
    k_start = next(k for k in range(len(path)) if np.abs(path[k] - start).max() <= 1e-7)
    assert all(previous.path_distance(path[k]) < 1e-9 for k in range(k_start + 1))
    assert np.abs(path[-1] - new[-1]).max() <= 1e-7         # within min_motion
    # a driver that gets it ``delay`` late replaces its trajectory from where it is then
    # commanded (joint_trajectory_controller): no joint is faster than the limit
    arrived = previous.commanded(sent + delay)
    assert np.all(_speeds([arrived, *path[1:]], [0.0, *times[1:]]) <= V_MAX * (1 + 1e-9))
    assert len(path) >= 2 or sent >= previous.end      # a driver still moving is always told
