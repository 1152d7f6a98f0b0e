"""Pure parts of the container's loop: cached subscriber counts and the executor rounds per batch (no ROS graph)."""
from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy")

from mrnav_sim.ros.container import CallTally, Container, Member, _guard  # noqa: E402
from mrnav_sim.ros.subscriber_count import SubscriberCount  # noqa: E402


class FakePublisher:
    """Counts how often the middleware is asked; ``matched`` is what it answers."""

    def __init__(self, matched: int) -> None:
        self.matched = matched
        self.asked = 0

    def get_subscription_count(self) -> int:
        self.asked += 1
        return self.matched


def test_subscriber_count_asks_the_middleware_once_per_period_and_again_after_refresh():
    pub = FakePublisher(1)
    count = SubscriberCount(pub, period_s=3600.0)
    assert [count.count() for _ in range(100)] == [1] * 100
    assert pub.asked == 1
    pub.matched = 2  # a subscriber matched: seen after a refresh (or once the period is over)
    assert count.count() == 1
    count.refresh()
    assert count.count() == 2 and pub.asked == 2


def test_subscriber_count_with_a_short_period_follows_the_middleware():
    pub = FakePublisher(0)
    count = SubscriberCount(pub, period_s=1e-4)
    assert count.count() == 0
    pub.matched = 3
    deadline = time.monotonic() + 5.0
    while count.count() != 3 and time.monotonic() < deadline:
        pass
    assert count.count() == 3


class FakeExecutor:
    """Runs one queued callback per spin_once, like rclpy's executors; records how many rounds it was given."""

    def __init__(self, queue: list) -> None:
        self.queue = queue
        self.rounds = 0

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.rounds += 1
        if self.queue:
            self.queue.pop(0)()


def _container_with(queue: list, tally: CallTally) -> Container:
    c = Container.__new__(Container)  # only the loop's state: no rclpy context needed
    c.tally = tally
    c.executor = FakeExecutor(queue)
    return c


def test_executor_rounds_stop_at_the_first_idle_one_and_never_exceed_the_budget():
    tally = CallTally()
    c = _container_with([], tally)
    c._run_ready(Container.READY_BUDGET)
    assert c.executor.rounds == 1  # nothing ready: one (idle, ~0.1 ms) round, not READY_BUDGET of them
    member = Member(name="m", kind="controller")
    ran = []
    c = _container_with([_guard(member, lambda k=k: ran.append(k), tally) for k in range(3)], tally)
    c._run_ready(Container.READY_BUDGET)
    assert ran == [0, 1, 2] and c.executor.rounds == 4  # three that ran, then the idle one that ended them
    backlog = [_guard(member, lambda k=k: ran.append(k), tally) for k in range(3 * Container.READY_BUDGET)]
    c = _container_with(backlog, tally)
    c._run_ready(Container.READY_BUDGET)
    assert c.executor.rounds == Container.READY_BUDGET  # a backlog: the budget, then the handed-over batch
    assert len(backlog) == 2 * Container.READY_BUDGET


def test_a_full_batch_gives_every_round_even_when_idle():
    tally = CallTally()
    c = _container_with([], tally)
    c._run_ready(Container.READY_BUDGET, stop_when_idle=False)
    assert c.executor.rounds == Container.READY_BUDGET  # work the tally cannot see still gets its rounds
