"""WaitSetExecutor: the executor every node of the graph spins on. Subscriptions (drained), timers,
services and clients, guard conditions, tasks, entities added while spinning, and shutdown."""

from __future__ import annotations

import time

import pytest
import rclpy
from bore_common.wait_set_executor import WaitSetExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Int32  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

pytestmark = pytest.mark.ros

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def spin_until(executor: WaitSetExecutor, condition, timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.05)
    return condition()


def test_subscription_messages_arrive_in_order_and_are_drained(context) -> None:
    node = rclpy.create_node("wse_sub", context=context)
    got: list[int] = []
    node.create_subscription(Int32, "/wse/numbers", lambda m: got.append(m.data), QOS)
    pub = node.create_publisher(Int32, "/wse/numbers", QOS)
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0)
    for i in range(50):
        pub.publish(Int32(data=i))
    assert spin_until(executor, lambda: len(got) == 50)
    assert got == list(range(50))
    executor.shutdown()
    node.destroy_node()


def test_timer_service_client_and_future(context) -> None:
    node = rclpy.create_node("wse_srv", context=context)
    ticks: list[float] = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))

    def serve(_req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success, resp.message = True, "served"
        return resp

    node.create_service(Trigger, "/wse/trigger", serve)
    client = node.create_client(Trigger, "/wse/trigger")
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    assert spin_until(executor, client.service_is_ready)
    future = client.call_async(Trigger.Request())
    done_callbacks: list[bool] = []
    future.add_done_callback(lambda f: done_callbacks.append(f.result().success))
    executor.spin_until_future_complete(future, timeout_sec=20.0)
    assert future.done() and future.result().message == "served"
    assert spin_until(executor, lambda: done_callbacks == [True])  # run as a task of the executor
    assert spin_until(executor, lambda: len(ticks) >= 3)
    executor.shutdown()
    node.destroy_node()


def test_entities_added_and_removed_while_spinning(context) -> None:
    node = rclpy.create_node("wse_dyn", context=context)
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    executor.spin_once(timeout_sec=0.01)
    fired: list[str] = []
    timer = node.create_timer(0.01, lambda: fired.append("a"))
    assert spin_until(executor, lambda: "a" in fired)
    node.destroy_timer(timer)
    executor.spin_once(timeout_sec=0.01)
    count = len(fired)
    for _ in range(10):
        executor.spin_once(timeout_sec=0.02)
    assert len(fired) == count  # a destroyed timer is gone from the wait set
    second = rclpy.create_node("wse_dyn2", context=context)
    second.create_timer(0.01, lambda: fired.append("b"))
    executor.add_node(second)
    assert spin_until(executor, lambda: "b" in fired)
    task = executor.create_task(lambda: 42)
    assert spin_until(executor, task.done) and task.result() == 42
    executor.shutdown()
    second.destroy_node()
    node.destroy_node()


def test_callback_exception_propagates(context) -> None:
    node = rclpy.create_node("wse_err", context=context)

    def boom() -> None:
        raise RuntimeError("callback failed")

    node.create_timer(0.01, boom)
    executor = WaitSetExecutor(context=context)
    executor.add_node(node)
    with pytest.raises(RuntimeError, match="callback failed"):
        spin_until(executor, lambda: False, timeout=5.0)
    executor.shutdown()
    node.destroy_node()


def test_services_are_polled_not_waited_for_on_every_wake_up(context) -> None:
    """A server whose node sees nothing else still answers (its blocking wait wakes for the poll),
    while a stream of messages does not add the services to every wait."""

    server = rclpy.create_node("wse_poll_srv", context=context)
    served: list[float] = []

    def serve(_req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        served.append(time.monotonic())
        resp.success = True
        return resp

    server.create_service(Trigger, "/wse/poll", serve)
    got: list[int] = []
    server.create_subscription(Int32, "/wse/poll_numbers", lambda m: got.append(m.data), QOS)
    server_exec = WaitSetExecutor(context=context)
    server_exec.add_node(server)
    added: list[int] = []
    real_wait = server_exec._wait_and_dispatch

    def counting(timeout_sec: float | None) -> None:
        added.append(int(server_exec._next_service_poll * 1e9))
        real_wait(timeout_sec)

    server_exec._wait_and_dispatch = counting
    import threading

    spinner = threading.Thread(target=server_exec.spin, daemon=True)  # blocks without a timeout
    spinner.start()

    client_ctx = rclpy.Context()
    rclpy.init(context=client_ctx)
    try:
        caller = rclpy.create_node("wse_poll_cli", context=client_ctx)
        client = caller.create_client(Trigger, "/wse/poll")
        pub = caller.create_publisher(Int32, "/wse/poll_numbers", QOS)
        client_exec = WaitSetExecutor(context=client_ctx)
        client_exec.add_node(caller)
        assert client.wait_for_service(timeout_sec=20.0)
        polls_before = len(added)
        future = client.call_async(Trigger.Request())
        client_exec.spin_until_future_complete(future, timeout_sec=20.0)
        # Answered while nothing else reached the server (no message sent yet): the wait that took the
        # request woke for the service poll, not for another entity.
        assert future.done() and future.result().success
        assert len(served) == 1 and got == [] and len(added) > polls_before
        # 200 messages in a burst: the server wakes for them, but polls its services at most once per
        # period, so most of those wake-ups do not renew the poll deadline.
        assert spin_until(client_exec, lambda: pub.get_subscription_count() > 0)
        before = len(added)
        for i in range(200):
            pub.publish(Int32(data=i))
            if i % 20 == 0:
                client_exec.spin_once(timeout_sec=0.0)
        deadline = time.monotonic() + 20.0
        while len(got) < 200 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert got == list(range(200))
        wakes = added[before:]
        assert len(set(wakes)) < len(wakes)  # several wake-ups shared one poll deadline
        client_exec.shutdown()
        caller.destroy_node()
    finally:
        client_ctx.try_shutdown()
        server_exec.shutdown()
        spinner.join(timeout=5.0)
        server.destroy_node()
