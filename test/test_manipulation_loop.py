# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ManipulationLoop against a simulated driver, for any sequence of goals, stalls and silences.

The driver is simulated here, independently of gripper_sim, as joint_trajectory_controller
behaves: a trajectory that arrives replaces the running one from where the driver is commanded
at that instant, positions interpolated linearly to each point at its time_from_start. Time is
simulated too (10 ms steps), so the planning time, the delivery delay and the silences are drawn
by hypothesis while the real OrientationPlanner plans on the paper's gripper.
"""
from dataclasses import replace
import math

from hypothesis import example, given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from softfinger_ros.core.orientation_planner import DELIVERY_ALLOWANCE
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.manipulation_loop import (ABORTED, action_targets, EndKind, EXECUTING,
                                                    Goal, GoalRefused, IDLE, LoopSettings,
                                                    ManipulationLoop, SUCCEEDED,
                                                    yaw_of_quaternion)


STEP = 0.01             # [s] of the simulation, and the driver's joint_states period
TICK = 0.05             # [s] of the loop's timer
SETTINGS = LoopSettings(max_joint_velocity=0.5, joint_tolerance=0.02, divergence_timeout=0.5,
                        joint_state_timeout=0.5)
LIMITS = {'wide': (-0.5 * math.pi, 0.5 * math.pi), 'tight': (-0.3, 0.35)}
SLACK = 1e-9            # relative, on the velocity limit (float rounding of the times)


class Driver:
    """A joint_trajectory_controller: piecewise-linear in time, replaced from where it is."""

    def __init__(self, position=(0.0, 0.0)):
        self.times = [0.0]
        self.points = [np.array(position, float)]
        self.fastest = 0.0          # [rad/s] the largest joint speed it was commanded

    def commanded(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.times, [p[j] for p in self.points]) for j in (0, 1)])

    def receive(self, trajectory, t: float) -> None:
        start = self.commanded(t)
        self.times = [t, *(t + trajectory.times)]
        self.points = [start, *trajectory.angles]
        for k in range(1, len(self.times)):
            step = float(np.abs(self.points[k] - self.points[k - 1]).max())
            self.fastest = max(self.fastest, step / (self.times[k] - self.times[k - 1]))


class Simulation:
    """The loop, the driver, a planner thread with a drawn duration, a clock."""

    def __init__(self, limits, planning_times, delays, wall_per_clock=1.0):
        self.loop = ManipulationLoop(paper_gripper(), limits, SETTINGS)
        self.wall_per_clock = wall_per_clock    # the planner's wall seconds per clock second
        self.taken = []     # (a job's plan start, when its result is taken, the running end)
        self.limits = limits
        self.driver = Driver()
        self.t = 0.0
        self.planning_times, self.delays = list(planning_times), list(delays)
        self.job = None             # (job, when it is done)
        self.in_flight = []         # (trajectory, when it arrives)
        self.published = []
        self.stalled_at = None      # (time, position) once the driver stopped moving
        self.silent_until = -1.0
        self.last_sent = -math.inf  # of the driver's latest joint state
        self.longest_gap = 0.0      # [s] between two of its joint states (silences end to end)
        self.fresh_since = 0.0      # when the execution started without a previous one running
        self.diverged_at = []
        self.ends = []
        self.reported = None        # the joints the driver reported last
        self.sent = []     # (trajectory, the joints the driver reported and where it was commanded
        #                    when it was sent)

    def position(self) -> np.ndarray:
        return (self.stalled_at[1] if self.stalled_at is not None
                else self.driver.commanded(self.t))

    def step(self) -> None:
        loop, t = self.loop, self.t
        if self.job is None:
            job = loop.take_job(t)
            if job is not None:
                job.run()
                took = self.planning_times.pop(0) if self.planning_times else 0.05
                job.duration = took * self.wall_per_clock       # as the planner measures it
                self.job = (job, t + took)
                running = loop.execution
                self.taken.append((job.plan_start, t + took,
                                   running.end if running is not None else -math.inf))
        if self.job is not None and t >= self.job[1] - 1e-12:
            job, _ = self.job
            self.job = None
            before = loop.execution, loop.state
            was_running = loop.state == EXECUTING
            trajectory = loop.finish_job(job, t)
            if trajectory is None and loop.execution is before[0]:   # refused or planned again
                assert loop.state == before[1]       # nothing changes
            elif loop.execution is not before[0] and not was_running:
                # judged from when its first point is due at the driver
                self.fresh_since = t + (trajectory.times[0] if trajectory is not None else 0.0)
            self._send(trajectory)
        for item in list(self.in_flight):
            if t >= item[1] - 1e-12:
                self.in_flight = [x for x in self.in_flight if x is not item]
                self.driver.receive(item[0], item[1])
        if t >= self.silent_until:
            self.reported = self.position()
            loop.joint_state(tuple(self.reported), t)
            if self.last_sent > -math.inf:
                self.longest_gap = max(self.longest_gap, t - self.last_sent)
            self.last_sent = t
        if round(t / STEP) % round(TICK / STEP) == 0:
            loop.tick(t)
        if loop.diverged_reason and (not self.diverged_at or self.diverged_at[-1] < t - STEP):
            self.diverged_at.append(t)
        self.ends += loop.take_ended()
        self.check_reported()
        self.t = round(t + STEP, 9)

    def _send(self, trajectory) -> None:
        if trajectory is None:
            return
        self.published.append(trajectory)
        self.sent.append((trajectory, self.reported, self.driver.commanded(self.t)))
        delay = self.delays.pop(0) if self.delays else 0.0
        # one publisher's messages arrive in the order sent (DDS keeps a writer's order): a
        # trajectory is never overtaken by a later one, however short the later one's delay
        arrival = max([self.t + delay, *(when for _, when in self.in_flight)])
        self.in_flight.append((trajectory, arrival))

    def check_reported(self) -> None:
        """Check that a stopped or silent driver is diverged within divergence_timeout."""
        loop, t, timeout = self.loop, self.t, SETTINGS.divergence_timeout
        if loop.state != EXECUTING:
            return
        late = timeout + TICK + 2 * STEP
        assert t - self.last_sent < late, f'silent since {self.last_sent:.2f} s, still executing'
        if self.stalled_at is None:
            return
        since = max(self.stalled_at[0], self.fresh_since)
        stop = self.stalled_at[1]

        def far(at):
            return np.abs(loop.execution.commanded(at) - stop).max() > SETTINGS.joint_tolerance

        if t - since >= late and far(t) and far(t - TICK - STEP):
            raise AssertionError(f'stopped at {self.stalled_at[0]:.2f} s, still executing at '
                                 f'{t:.2f} s')

    def move_driver(self, position) -> None:
        """Put the driver elsewhere (restarted, moved by hand): it holds there."""
        self.driver.times, self.driver.points = [self.t], [np.array(position, float)]
        self.in_flight.clear()
        self.stalled_at = None

    def fastest_from_reported(self) -> float:
        """Return the fastest segment [rad/s] of what was sent, from the joints reported then."""
        fastest = 0.0
        for trajectory, reported, _ in self.sent:
            points = np.vstack([reported, trajectory.angles])
            times = np.concatenate(([0.0], trajectory.times))
            fastest = max(fastest, float((np.abs(np.diff(points, axis=0)).max(axis=1)
                                          / np.diff(times)).max()))
        return fastest

    def run_until(self, t_end: float) -> None:
        while self.t < t_end - 1e-12:
            self.step()


def _grasped(limits=LIMITS['wide'], planning_times=(), delays=(), wall_per_clock=1.0):
    sim = Simulation(limits, planning_times, delays, wall_per_clock)
    sim.run_until(0.1)
    assert sim.loop.submit(Goal(normal_force=30.0, kind='force'), sim.t) == ''
    sim.run_until(2.0)
    assert sim.loop.state == SUCCEEDED
    return sim


events = st.lists(st.one_of(
    st.tuples(st.just('goal'), st.floats(0.0, 1.2),
              st.one_of(st.none(), st.floats(-3.5, 3.5)),       # [deg]: some out of reach
              st.one_of(st.none(), st.floats(5.0, 120.0))),     # [N]
    st.tuples(st.just('unparsed'), st.floats(0.0, 0.5)),
    st.tuples(st.just('stall'), st.floats(0.0, 1.0)),
    st.tuples(st.just('silence'), st.floats(0.0, 1.0), st.floats(0.05, 1.5)),
    st.tuples(st.just('cancel'), st.floats(0.0, 0.5))), min_size=1, max_size=8)


# found by this test: a goal pre-empting a trajectory whose first step was timed from where the
# driver was commanded after a divergence planned from the wrong one of the two positions
STALL_THEN_GOALS = [('stall', 0.0), ('goal', 0.0, 1.0, None), ('goal', 1.0, None, None),
                    ('goal', 0.5, None, None)]
# and a goal after the trajectory of a stalled driver was over, timed from the measured joints
# only, while the driver held that trajectory's last point (0.52 rad/s)
STALL_AFTER_THE_END = [('stall', 0.0), ('goal', 0.0, None, 5.0), ('goal', 0.5, None, None)]
# and a cancel after a stalled driver's trajectory was over (nothing sent), a goal with no
# targets (nothing sent), then a goal: timed from the measured joints only, while the driver
# held the canceled trajectory's end (0.52 rad/s)
CANCEL_AFTER_THE_END = [('stall', 0.0), ('goal', 0.0, None, 5.0), ('cancel', 0.5),
                        ('goal', 0.0, None, None), ('goal', 1.0, None, 5.0)]
# and a cancel 0.02 s into a trajectory from a stalled driver that was still commanded at the
# aborted one's end: the hold on the new path was timed from the measured joints only (0.52)
CANCEL_ON_ITS_WAY = [('stall', 0.0), ('goal', 0.0, None, 5.0), ('goal', 1.0, None, None),
                     ('cancel', 0.0625)]
# and a pre-emption planned while the driver was silent for 0.37 s, delivered 0.09 s late:
# the driver had gone on along the latest trajectory, 0.02 rad from where the loop thought it
# was commanded and moving slowly back, and was called stopped (a following driver, aborted)
SILENT_PRE_EMPTION = [('goal', 0.0, 2.336018333279423, None),
                      ('goal', 1.0237604367724178, None, 79.626338218126),
                      ('unparsed', 0.0284422699985798), ('unparsed', 0.49999999999999994),
                      ('unparsed', 0.0), ('unparsed', 0.2585639647008923),
                      ('goal', 0.5860377539516394, None, None),
                      ('silence', 0.02, 0.3736691830738712)]
# and a cancel sent 0.01 s after a goal's trajectory, with a shorter delay: the simulated
# driver got the hold first, then ran the canceled trajectory (0.83 rad/s to the next goal);
# DDS keeps one writer's order, so the simulation now does too
STALL_CANCEL_PREEMPT = [('stall', 0.0), ('goal', 0.0, None, None),
                        ('goal', 0.426982680024557, None, 105.28622118189739),
                        ('cancel', 0.11189652234765315), ('goal', 0.426982680024557, None, 5.0)]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(events=STALL_THEN_GOALS, limits='wide', planning_times=[], delays=[])
@example(events=STALL_AFTER_THE_END, limits='tight', planning_times=[], delays=[])
@example(events=[('stall', 0.0), ('goal', 0.0, None, 5.0), ('cancel', 0.3)], limits='tight',
         planning_times=[], delays=[])
@example(events=STALL_THEN_GOALS, limits='wide', planning_times=[],
         delays=[0.0442, 0.0650, 0.0613, 0.0129, 0.0660, 0.0471, 0.0, 0.0661])
@example(events=SILENT_PRE_EMPTION, limits='wide',
         planning_times=[0.2846952121487537, 0.0, 0.3435626009876576, 0.2797056915701362],
         delays=[0.0, 0.08196610515912904, 0.0, 0.09115269965775381])
@example(events=[('silence', 0.0, 0.25), ('silence', 0.25, 0.375), ('goal', 0.125, None, None)],
         limits='tight', planning_times=[], delays=[])
@example(events=CANCEL_ON_ITS_WAY, limits='tight', planning_times=[], delays=[])
@example(events=CANCEL_AFTER_THE_END, limits='tight', planning_times=[], delays=[])
@example(events=STALL_CANCEL_PREEMPT, limits='tight',
         planning_times=[0.0, 0.0, 0.10343938747131481], delays=[0.0, 0.041375528877342985])
@given(events=events, limits=st.sampled_from(sorted(LIMITS)),
       planning_times=st.lists(st.floats(0.0, 0.8), max_size=10),
       delays=st.lists(st.floats(0.0, DELIVERY_ALLOWANCE), max_size=10))
def test_any_sequence_of_goals_stalls_and_silences(events, limits, planning_times, delays):
    sim = _grasped(LIMITS[limits], planning_times, delays)
    loop = sim.loop
    goals = []
    for event in events:
        sim.run_until(sim.t + event[1])
        kind = event[0]
        if kind == 'goal':
            theta = None if event[2] is None else math.radians(event[2])
            goal = Goal(theta, event[3], 'action', token=object())
            goals.append(goal)
            before = loop.execution, loop.state
            if loop.submit(goal, sim.t):           # refused at once: nothing changes
                assert (loop.execution, loop.state) == before
        elif kind == 'unparsed':
            before = loop.execution, loop.state
            goal = Goal(kind='orientation')
            goals.append(goal)
            loop.refuse(goal, 'orientation goal is not a rotation (quaternion norm 0.0)')
            assert (loop.execution, loop.state) == before
            assert loop.goal_state == ('planning' if loop.pending or loop.job else 'refused')
        elif kind == 'stall' and sim.stalled_at is None:
            sim.stalled_at = (sim.t, sim.position())
        elif kind == 'silence':
            sim.silent_until = sim.t + event[2]
        elif kind == 'cancel' and goals:
            sim._send(loop.cancel(goals[-1].token, sim.t))
    sim.run_until(sim.t + 3.0)
    longest_silence = sim.longest_gap - STEP      # silences one after the other are one
    low, high = LIMITS[limits]
    for trajectory in sim.published:     # every point finite and within min/max_angle
        assert np.all(np.isfinite(trajectory.angles)) and np.all(np.isfinite(trajectory.times))
        assert trajectory.angles.min() >= low and trajectory.angles.max() <= high
        assert np.all(np.diff([0.0, *trajectory.times]) > 0.0)
    # from where the driver was commanded when each trajectory arrived: never too fast
    assert sim.driver.fastest <= SETTINGS.max_joint_velocity * (1 + SLACK)
    # a driver that follows and talks is never called diverged
    if sim.stalled_at is None and longest_silence < SETTINGS.divergence_timeout - 2 * TICK:
        assert not sim.diverged_at, loop.diverged_reason
    # every goal ends once, or is the one that runs or waits
    ended = [end.goal for end in sim.ends]
    running = {id(g) for g in (loop.active, loop.pending) if g is not None}
    for goal in goals:
        assert ended.count(goal) + (id(goal) in running) == 1


histories = st.lists(st.one_of(
    st.tuples(st.just('goal'), st.floats(0.0, 1.2),
              st.one_of(st.none(), st.floats(-2.0, 2.0)),       # [deg]
              st.one_of(st.none(), st.floats(10.0, 60.0))),     # [N]
    st.tuples(st.just('restart'), st.floats(0.0, 1.0), st.floats(0.0, 1.5)),   # down this long
    st.tuples(st.just('jump'), st.floats(0.0, 1.0), st.floats(-0.08, 0.08),
              st.floats(-0.08, 0.08)),
    st.tuples(st.just('freeze'), st.floats(0.0, 1.0), st.floats(0.0, 2.0)),   # this long
    st.tuples(st.just('cancel'), st.floats(0.0, 0.5))), min_size=1, max_size=7)

# issue 25: grasped at 30 N, the driver restarts open, a 30 N goal (today planned from the old
# command, 0.1136 rad, and sent at 1.04 rad/s from where the driver is)
RESTART_THEN_GRASP = [('restart', 0.0, 1.0), ('goal', 0.5, None, 30.0)]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(history=RESTART_THEN_GRASP, planning_times=[], delays=[])
@example(history=[('goal', 0.0, 2.0, None), ('jump', 0.3, -0.05, 0.05), ('goal', 0.1, 0.0, None)],
         planning_times=[0.1], delays=[])
@example(history=[('goal', 0.0, 2.0, None), ('freeze', 0.3, 1.0), ('goal', 0.1, -1.0, None)],
         planning_times=[0.05], delays=[])
@given(history=histories, planning_times=st.lists(st.floats(0.0, 0.6), max_size=8),
       delays=st.lists(st.floats(0.0, DELIVERY_ALLOWANCE), max_size=8))
def test_no_segment_is_faster_than_the_limit_from_the_joints_the_driver_reports(
        history, planning_times, delays):
    """Issue 25, item 1: restarts, jumps, frozen drivers, pre-emptions; measured joints rule."""
    sim = _grasped(LIMITS['wide'], planning_times, delays)
    loop = sim.loop
    goals, frozen_until = [], None
    for event in history:
        sim.run_until(sim.t + event[1])
        kind = event[0]
        if frozen_until is not None and (sim.t >= frozen_until or kind in ('restart', 'jump')):
            sim.move_driver(sim.stalled_at[1])     # thawed where it stood
            frozen_until = None
        if kind == 'goal':
            theta = None if event[2] is None else math.radians(event[2])
            goals.append(Goal(theta, event[3], 'action', token=object()))
            loop.submit(goals[-1], sim.t)
        elif kind == 'restart':            # back open at (0, 0) after being down a while
            sim.move_driver((0.0, 0.0))
            sim.silent_until = sim.t + event[2]
        elif kind == 'jump':               # someone moved the fingers
            sim.move_driver(np.clip(sim.position() + event[2:], -0.3, 0.3))
        elif kind == 'freeze' and sim.stalled_at is None:
            sim.stalled_at = (sim.t, sim.position())
            frozen_until = sim.t + event[2]
        elif kind == 'cancel' and goals:
            sim._send(loop.cancel(goals[-1].token, sim.t))
    sim.run_until(sim.t + 3.0)
    fastest = sim.fastest_from_reported()
    assert fastest <= SETTINGS.max_joint_velocity * (1 + SLACK), (
        f'a segment at {fastest:.4f} rad/s from the joints the driver reported')


def test_a_refusal_changes_nothing_that_runs_and_a_stop_is_still_reported():
    # issue 19, item 1: +1.5 deg, 0.3 s later an unparsable goal, then the driver stops
    sim = _grasped()
    loop = sim.loop
    loop.submit(Goal(math.radians(1.5), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.3)
    execution = loop.execution
    assert loop.state == EXECUTING
    loop.refuse(Goal(kind='orientation'), 'orientation goal is not a rotation (quaternion norm '
                                          '0.0)')
    assert loop.execution is execution and loop.state == EXECUTING
    report = loop.report(sim.t)
    assert report.level == b'\x01' and report.message.startswith('goal refused: orientation goal '
                                                                 'is not a rotation')
    assert report.message.endswith('; the previous plan goes on')
    stopped = sim.t
    sim.stalled_at = (sim.t, sim.position())
    sim.run_until(stopped + SETTINGS.divergence_timeout + TICK + 2 * STEP)
    assert loop.state == ABORTED and 'the joints stopped' in loop.diverged_reason
    assert loop.report(sim.t).level == b'\x02'


def test_goals_on_stale_joint_states_are_refused():
    sim = _grasped()
    loop = sim.loop
    sim.silent_until = sim.t + 10.0
    sim.run_until(sim.t + 0.4)
    assert loop.submit(Goal(math.radians(0.5), kind='orientation'), sim.t) == ''   # 0.4 s old
    sim.run_until(sim.t + 1.6)
    reason = loop.submit(Goal(math.radians(1.0), kind='orientation'), sim.t)
    assert reason.startswith('the latest joint state is 2.0') and reason.endswith(
        's old (joint_state_timeout 0.5 s): is the driver running?')
    assert ManipulationLoop(paper_gripper(), LIMITS['wide'], SETTINGS).submit(
        Goal(normal_force=20.0), 0.0) == 'no joint state yet: is the driver running?'
    loop.bad_joint_state('closing angle(s) theta_r=2, theta_l=0 rad outside [-1.5, 1.5] rad',
                         sim.t)
    assert loop.submit(Goal(normal_force=20.0), sim.t).startswith(
        'the joint states cannot be used: closing angle(s) theta_r=2')


def test_a_goal_flood_is_coalesced_latest_wins():
    sim = _grasped(planning_times=[0.5] * 5)
    loop = sim.loop
    flood = [Goal(math.radians(d), kind='orientation', token=object())
             for d in np.linspace(-1.0, 1.0, 200)]
    first, *others = flood
    loop.submit(first, sim.t)
    sim.step()                                  # the first is being planned
    for goal in others:
        loop.submit(goal, sim.t)                # 199 goals in one step
    sim.run_until(sim.t + 4.0)
    assert loop.state == SUCCEEDED and loop.theta_goal == pytest.approx(math.radians(1.0))
    reasons = [end.reason for end in sim.ends]
    assert sum('superseded' in r for r in reasons) == 198      # all but the first and the last
    assert sum('pre-empted by goal' in r for r in reasons) == 1  # the first, by the last
    assert [end.goal for end in sim.ends[1:] if end.reached] == [flood[-1]]   # [0]: the grasp
    assert len(sim.published) == 3          # the grasp, the first and the last


def test_a_pre_empting_goal_starts_where_the_driver_is_commanded():
    # issue 19, item 2: pre-emption mid-motion with planning time and delivery delay
    delays = [0.0, 0.03, 0.05, 0.0]
    sim = _grasped(planning_times=[0.0, 0.3, 0.05], delays=delays)
    loop = sim.loop
    loop.submit(Goal(math.radians(2.0), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.6)
    assert loop.state == EXECUTING
    loop.submit(Goal(math.radians(-0.5), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.4)
    loop.submit(Goal(math.radians(1.0), kind='orientation'), sim.t)
    sim.run_until(sim.t + 4.0)
    assert loop.state == SUCCEEDED and len(sim.published) == 4
    assert sim.driver.fastest <= SETTINGS.max_joint_velocity * (1 + SLACK)
    assert not sim.diverged_at
    # each starts where the driver was commanded when it was sent: its first point is the next
    # vertex of a path from there (waypoints at most max_step apart), give or take how late the
    # driver got the trajectory before (it runs that much behind)
    for k, (trajectory, _, commanded) in enumerate(sim.sent[1:], 1):
        step = float(np.abs(trajectory.angles[0] - commanded).max())
        allowed = SETTINGS.max_step + SETTINGS.max_joint_velocity * delays[k - 1]
        assert step <= allowed * (1 + 1e-9), (k, step, allowed)


def test_a_pre_empting_plan_starts_where_the_driver_will_be_when_planning_ends():
    """Issue 29, item 3: planned ahead on the running trajectory, so the driver never goes back."""
    sim = _grasped(planning_times=[0.2, 0.2, 0.2])
    loop = sim.loop
    loop.submit(Goal(math.radians(2.0), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.8)
    assert loop.state == EXECUTING
    loop.submit(Goal(math.radians(2.2), kind='orientation'), sim.t)    # further the same way
    sim.run_until(sim.t + 4.0)
    assert loop.state == SUCCEEDED and len(sim.sent) == 3
    trajectory, _, commanded = sim.sent[-1]
    path = np.vstack([commanded, trajectory.angles])
    for j in (0, 1):     # each joint goes on the way it went: no step back along the old path
        steps = np.diff(path[:, j])
        assert np.all(steps * np.sign(steps.sum()) >= -1e-9), steps[:5]
    theta, force = loop.tracked()
    assert abs(theta - math.radians(2.2)) <= SETTINGS.goal_tolerance_yaw


def test_a_pre_empting_plan_is_timed_on_the_loops_clock_not_the_planners():
    """
    With sim time 4x faster than the wall, a plan of 0.1 s takes 0.4 s of /clock.

    The horizon learns the 0.4 s (hand-out to result on the loop's clock): from the third
    pre-empting plan on, one that starts on the running trajectory (before its end) starts no
    sooner than its result is taken (timed by the planner's wall time, each started 0.25-0.27 s
    in the driver's past).
    """
    sim = _grasped(planning_times=[0.4] * 8, wall_per_clock=0.25)
    loop = sim.loop
    for k in range(5):          # each goal pre-empts the running one (1.7-2.4 s long)
        loop.submit(Goal(math.radians(2.2 * (-1) ** k), kind='orientation'), sim.t)
        sim.run_until(sim.t + 0.6)
        assert loop.state == EXECUTING
    ahead = [(start - taken, end - start) for start, taken, end in sim.taken[-3:]]
    print(f'plan start minus result taken, running end minus plan start: {ahead}')
    assert all(before_end > 1e-6 for _, before_end in ahead), ahead     # on the running one
    assert all(late >= -1e-9 for late, _ in ahead), ahead
    reported = dict(loop.report(sim.t).values)['planning time [s]']
    assert float(reported) == pytest.approx(0.1)        # what the planner measured


def test_goals_merged_while_one_is_planned_keep_every_target():
    """Issue 29, item 3: an orientation goal, then a force goal, both waiting: both are kept."""
    sim = _grasped(planning_times=[0.3, 0.3, 0.3])
    loop = sim.loop
    loop.submit(Goal(math.radians(0.5), kind='orientation'), sim.t)
    sim.step()                                     # being planned
    assert loop.job is not None
    loop.submit(Goal(math.radians(1.0), kind='orientation'), sim.t)
    loop.submit(Goal(normal_force=40.0, kind='force'), sim.t)          # merged with the +1 deg
    sim.run_until(sim.t + 5.0)
    assert loop.state == SUCCEEDED
    theta, force = loop.tracked()
    assert abs(theta - math.radians(1.0)) <= SETTINGS.goal_tolerance_yaw
    assert abs(force - 40.0) <= SETTINGS.goal_tolerance_force


def test_joints_that_went_stale_while_a_goal_was_planned_refuse_it():
    """Issue 29, item 3: the joint states are checked again when the plan is done."""
    sim = _grasped(planning_times=[0.05, 1.0])
    loop = sim.loop
    sent = len(sim.published)
    loop.submit(Goal(math.radians(1.0), kind='orientation', token=object()), sim.t)
    sim.silent_until = sim.t + 3.0                 # the driver falls silent while it is planned
    sim.run_until(sim.t + 1.5)
    assert len(sim.published) == sent              # nothing sent on stale joints
    (end,) = [e for e in sim.ends if e.goal.kind == 'orientation']
    assert not end.reached and end.refused and end.kind is EndKind.REFUSED
    assert end.reason.startswith('the latest joint state is 1.0')
    assert end.reason.endswith('(while the goal was planned)')


@pytest.mark.parametrize('scale', [1.0, 1e160, 1e-170, 1e300, 1e-300])
def test_a_quaternion_of_any_scale_is_a_rotation(scale):
    yaw = math.radians(1.25)
    q = (0.0, 0.0, math.sin(yaw / 2) * scale, math.cos(yaw / 2) * scale)
    assert yaw_of_quaternion(*q) == pytest.approx(yaw, abs=1e-12)
    assert yaw_of_quaternion(*(-v for v in q)) == pytest.approx(yaw, abs=1e-12)   # -q: the same
    with pytest.raises(GoalRefused, match='axis other than z'):
        yaw_of_quaternion(0.1 * scale, 0.0, 0.0, scale)


def test_quaternions_that_are_no_rotations_and_action_goals_that_do_not_parse():
    with pytest.raises(GoalRefused, match=r'not a rotation \(quaternion norm 0.0\)'):
        yaw_of_quaternion(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(GoalRefused, match='not a rotation'):
        yaw_of_quaternion(0.0, 0.0, math.inf, 1.0)
    assert action_targets(math.nan, math.nan, '', 'gripper_base') == (None, None)
    assert action_targets(0.1, 20.0, 'gripper_base', 'gripper_base') == (0.1, 20.0)
    assert action_targets(2 * math.pi + 0.1, math.nan, '', 'gripper_base')[0] == pytest.approx(0.1)
    for args, text in (((0.1, 20.0, 'world', 'gripper_base'),
                        "orientation goal in frame 'world', expected 'gripper_base'"),
                       ((math.inf, 20.0, '', 'gripper_base'), 'finite angle or NaN'),
                       ((0.0, -1.0, '', 'gripper_base'), r'finite force > 0 N or NaN, got -1.0'),
                       ((0.0, math.inf, '', 'gripper_base'), 'finite force > 0 N')):
        with pytest.raises(GoalRefused, match=text):
            action_targets(*args)


def test_idle_and_stale_status():
    loop = ManipulationLoop(paper_gripper(), LIMITS['wide'], SETTINGS)
    report = loop.report(0.0)
    assert loop.state == IDLE and report.level == b'\x01'
    assert report.message == 'idle: no goal yet; no joint state yet: is the driver running?'
    loop.joint_state((0.0, 0.0), 1.0)
    assert loop.report(1.2).level == b'\x00' and loop.report(1.2).message == 'idle: no goal yet'


def test_divergence_from_rest_is_timed_from_when_the_first_point_is_due():
    """Issue 25, item 3: a driver that never moves, divergence_timeout 0.2 s."""
    sim = Simulation(LIMITS['wide'], [0.0], [])
    loop = sim.loop
    loop.reconfigure(loop.gripper, loop.angle_limits, replace(SETTINGS, divergence_timeout=0.2))
    sim.run_until(0.1)
    sim.stalled_at = (sim.t, sim.position())      # it reports, but never moves
    loop.submit(Goal(normal_force=30.0, kind='force'), sim.t)
    while not sim.published:
        sim.step()
    sent, due = sim.t - STEP, sim.published[0].times[0]
    while loop.state == EXECUTING:
        sim.step()
    assert loop.state == ABORTED and 'the joints stopped' in loop.end_reason
    print(f'diverged {sim.t - STEP - sent:.3f} s after the trajectory was sent, its first point '
          f'due at {due:.3f} s')
    assert sim.t - STEP - sent >= due + 0.2 - 1e-9


def test_a_canceled_goal_says_canceled_and_keeps_its_progress():
    """Issue 25, item 3: canceled (not 'goal reached', progress 1) on the status."""
    sim = _grasped()
    loop = sim.loop
    goal = Goal(math.radians(-2.0), kind='action', token=object())
    loop.submit(goal, sim.t)
    sim.run_until(sim.t + 0.5)
    assert loop.state == EXECUTING
    progress = loop.progress(sim.t)
    sim._send(loop.cancel(goal.token, sim.t))
    sim.run_until(sim.t + 1.0)
    report = loop.report(sim.t)
    assert loop.state == 'canceled' and report.level == b'\x00'
    assert report.message.startswith('canceled')
    kept = float(dict(report.values)['progress [1]'])
    assert kept == pytest.approx(progress, abs=0.01) and kept < 1.0
    assert [(end.goal, end.reached, end.reason, end.kind) for end in sim.ends[-1:]] == [
        (goal, False, 'canceled', EndKind.CANCELED)]
    assert EndKind.CANCELED.terminal == 'canceled' and EndKind.DIVERGED.terminal == 'aborted'


def test_a_cancel_after_the_end_holds_a_stalled_driver_where_it_is():
    """A cancel once a stalled driver's trajectory is over: held at the joints it reports."""
    sim = _grasped(LIMITS['tight'])
    loop = sim.loop
    sim.stalled_at = (sim.t, sim.position())
    goal = Goal(normal_force=5.0, kind='action', token=object())     # opening, 0.065 rad
    loop.submit(goal, sim.t)
    sim.run_until(sim.t + 0.5)
    assert loop.state == EXECUTING and sim.t > loop.execution.end
    pushed_to = sim.driver.commanded(sim.t)
    assert np.abs(pushed_to - sim.stalled_at[1]).max() > 0.05      # commanded far from it
    hold = loop.cancel(goal.token, sim.t)
    assert hold is not None and loop.state == 'canceled'
    sim._send(hold)
    sim.run_until(sim.t + 1.0)
    assert np.abs(sim.driver.commanded(sim.t) - sim.stalled_at[1]).max() < 1e-9
    assert sim.driver.fastest <= SETTINGS.max_joint_velocity * (1 + SLACK)


def test_a_hold_up_of_the_node_is_never_the_drivers_silence():
    """
    A node held up for 0.8 s (its timer first, the queued joint states after): no divergence.

    The driver went on publishing; its joint states wait in the node's queue. The tick that
    comes first after the hold-up judges nothing; the next one, after the joint states, does.
    """
    sim = _grasped()
    loop = sim.loop
    loop.submit(Goal(math.radians(1.5), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.3)
    assert loop.state == EXECUTING
    held = 0.8
    assert held > SETTINGS.divergence_timeout + TICK
    sim.t = round(sim.t + held, 9)       # the driver moves on; the loop hears nothing
    loop.tick(sim.t)
    assert loop.state == EXECUTING and loop.diverged_reason == ''
    sim.run_until(sim.t + 2.0)
    assert loop.state == SUCCEEDED, loop.end_reason


def test_a_silent_driver_is_reported_by_a_node_that_is_always_late():
    """Every tick 0.6 divergence_timeout after the one before: at most one is passed over."""
    sim = _grasped()
    loop = sim.loop
    loop.submit(Goal(math.radians(1.5), kind='orientation'), sim.t)
    sim.run_until(sim.t + 0.3)
    assert loop.state == EXECUTING
    gap, silent_since = 0.6 * SETTINGS.divergence_timeout, sim.t - STEP
    loop.tick(round(sim.t + gap, 9))                    # passed over
    assert loop.state == EXECUTING
    loop.tick(round(sim.t + 2 * gap, 9))                # 1.2 timeouts of silence: judged
    assert loop.state == ABORTED and 'no joint states for' in loop.end_reason
    silence = float(loop.end_reason.split('no joint states for ')[1].split(' s')[0])
    assert silence == pytest.approx(sim.t + 2 * gap - silent_since, abs=0.006)
