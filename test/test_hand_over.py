"""HandOver: the trajectory generator's plan / hand-over / retry / resend policy on the graph
clock, driven with joint states as the node gets them (no DDS)."""

import numpy as np
import pytest

from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
from robolab_ros.trajectories.generation import GeneratorLimits, TrajectoryGenerator
from robolab_ros.trajectories.planning import PlanRejected
from robolab_ros.trajectories.hand_over import (QUEUE_MARGIN_S, RESEND_PERIOD_S, HandOver,
                                                JointPath, PosePath)

READY = np.array(IIWA_READY)
LEAD = 0.2
DT = 0.002


@pytest.fixture
def hand_over(iiwa):
    gen = TrajectoryGenerator(iiwa, GeneratorLimits(np.full(7, 1.0), np.full(7, 2.0),
                                                    np.full(7, 10.0)), 'quintic')
    return HandOver(gen, IIWA_JOINTS, LEAD)


def test_a_path_before_any_state_is_planned_on_the_first_and_handed_over_on_the_next(
        hand_over):
    step = hand_over.request(JointPath.checked(['lbr_iiwa_joint_1'], [[0.3]], IIWA_JOINTS))
    assert step.publish is None and hand_over.busy
    assert hand_over.state(1.0, READY).publish is None   # planned from here, 0.2 s ahead
    step = hand_over.state(1.0 + DT, READY)
    plan = step.publish
    assert plan is not None and plan.t_start == pytest.approx(1.0 + LEAD)
    q_end = plan.sample(plan.t_end)[0]
    np.testing.assert_allclose(q_end, [0.3] + list(READY[1:]), atol=1e-9)  # others kept
    assert hand_over.status() == 'sending a trajectory until it starts'


def test_the_plan_is_resent_every_period_until_shortly_before_its_start(hand_over):
    hand_over.state(0.0, READY)
    hand_over.request(JointPath(list(IIWA_JOINTS), [READY + 0.1]))
    plan = hand_over.state(DT, READY).publish
    resent = [t for t in np.arange(2 * DT, 0.5, DT) if hand_over.state(t, READY).resend]
    gaps = np.diff([DT] + resent)
    np.testing.assert_allclose(gaps, RESEND_PERIOD_S, atol=DT + 1e-12)
    assert resent[-1] < plan.t_start - RESEND_PERIOD_S
    assert not hand_over.busy and hand_over.status() == 'idle'


def test_a_late_hand_over_is_planned_again_with_twice_the_lead_then_dropped(hand_over):
    hand_over.state(0.0, READY)
    hand_over.request(JointPath(list(IIWA_JOINTS), [READY + 0.1]))
    # the next state the node sees is already past the start minus the margin: too late
    t = LEAD - QUEUE_MARGIN_S
    step = hand_over.state(t, READY)
    assert step.publish is None and hand_over.lead == pytest.approx(2 * LEAD)
    step = hand_over.state(t + 2 * LEAD - QUEUE_MARGIN_S + 1e-6, READY)   # late again
    assert step.publish is None and hand_over.lead == pytest.approx(4 * LEAD)
    step = hand_over.state(t + 2 * LEAD + DT, READY)                      # in time now
    assert step.publish is not None
    assert step.publish.t_start == pytest.approx(t + 2 * LEAD - QUEUE_MARGIN_S + 1e-6
                                                 + 4 * LEAD)
    # always late: dropped after MAX_ATTEMPTS, the motion in progress goes on
    ho = HandOver(hand_over.gen, IIWA_JOINTS, LEAD, max_attempts=2)
    ho.state(10.0, READY)
    ho.request(JointPath(list(IIWA_JOINTS), [READY]))
    assert ho.state(10.0 + LEAD, READY).dropped is None
    assert 'longer than 0.400 s 2 times' in ho.state(10.0 + 3 * LEAD, READY).dropped
    assert ho.path is None and ho.plan is None


def test_bad_paths_are_rejected_with_the_reason_and_no_subscriber_waits(hand_over, iiwa):
    hand_over.state(0.0, READY)
    with pytest.raises(PlanRejected, match=r"joint_names \['elbow'\]: expected distinct"):
        JointPath.checked(['elbow'], [[0.5]], IIWA_JOINTS)
    with pytest.raises(PlanRejected, match=r'points\[1\]\.positions \[nan\]: expected 1'):
        JointPath.checked(['lbr_iiwa_joint_2'], [[0.5], [np.nan]], IIWA_JOINTS)
    far = iiwa.fk(READY)
    far[:3, 3] = [3.0, 0.0, 0.5]                        # beyond reach
    assert hand_over.request(PosePath([far])).rejected
    step = hand_over.request(JointPath(list(IIWA_JOINTS), [READY]), subscribed=False)
    assert step.waiting and hand_over.path is not None
    assert hand_over.state(DT, READY, subscribed=False).waiting
    assert hand_over.state(2 * DT, READY).publish is None    # subscribed: planned now
    assert hand_over.state(3 * DT, READY).publish is not None


def test_a_path_after_a_pause_in_watching_waits_for_a_current_state(hand_over):
    # the node stopped watching /joint_states at t = 1 s; the arm's clock ran on meanwhile.
    # Planned from the old stamp, the plan would start in the past and be dropped as late.
    hand_over.state(1.0, READY)
    hand_over.stale()
    step = hand_over.request(JointPath(list(IIWA_JOINTS), [READY + 0.1]))
    assert step.publish is None and hand_over.plan is None and hand_over.busy
    assert hand_over.state(30.0, READY).publish is None         # planned from t = 30 s
    plan = hand_over.state(30.0 + DT, READY).publish
    assert plan is not None and plan.t_start == pytest.approx(30.0 + LEAD)
    assert hand_over.attempts == 0
