"""A single-threaded rclpy executor that dispatches straight from one wait set.

rclpy's ``SingleThreadedExecutor`` rebuilds its wait set over every entity of every node at each
wake-up and wraps every callback in a ``Task`` (a coroutine): in the lockstep graph, where each
node handles a few messages per 10 ms tick, that machinery costs more CPU than the node's own
work. This executor keeps the entity list until it changes, waits on all of it, and then calls
the ready callbacks directly, draining every ready subscription with non-blocking takes. It runs
the same callbacks with the same semantics for this project's nodes (plain callables; tasks and
futures created with :meth:`create_task`, service clients' futures and coroutine callbacks are
still run through rclpy's ``Task``), so nodes need no change to use it.

Service servers (every node's parameter services, the simulator's and the gait's own) are polled
at most every :data:`SERVICE_POLL_PERIOD` of wall time, not in every wait: a node of the lockstep
graph waits several times per tick, and the parameter services would otherwise be added to each of
those waits. A request is answered within that period; clients (their responses) are waited for
in every wait.

It is a drop-in for ``SingleThreadedExecutor``: ``add_node``, ``spin``, ``spin_once``,
``spin_until_future_complete``, ``shutdown`` come from ``rclpy.executors.Executor``.
"""

from __future__ import annotations

import inspect
import threading
import time
from contextlib import ExitStack
from typing import Any

from rclpy.executors import Executor as _Executor
from rclpy.executors import ExternalShutdownException, ShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.task import Task
from rclpy.utilities import timeout_sec_to_nsec

_MESSAGE_ONLY = Subscription.CallbackType.MessageOnly

#: s of wall time between two waits that include the service servers.
SERVICE_POLL_PERIOD = 0.02


class WaitSetExecutor(_Executor):
    """Executor on a persistent entity list; callbacks run inline, in the calling thread."""

    def __init__(self, *, context: Any = None) -> None:
        super().__init__(context=context)
        self._key: tuple[int, ...] | None = None
        self._stack: ExitStack | None = None
        self._wait_set: Any = None
        self._subs: list[Any] = []
        self._timers: list[Any] = []
        self._services: list[Any] = []
        self._clients: list[Any] = []
        self._guards: list[Any] = []
        self._waitables: list[Any] = []
        self._dirty = True  # an entity or node was added or removed: rebuild before the next wait
        self._spin_lock = threading.Lock()
        self._spinning = False  # a thread is inside _spin_once (it owns the wait set then)
        self._next_service_poll = 0.0

    # ------------------------------------------------------------------ entities
    def _entities(self) -> tuple[list, list, list, list, list, list]:
        subs: list[Any] = []
        timers: list[Any] = []
        services: list[Any] = []
        clients: list[Any] = []
        guards: list[Any] = []
        waitables: list[Any] = []
        for node in self.get_nodes():
            subs.extend(node.subscriptions)
            timers.extend(node.timers)
            services.extend(node.services)
            clients.extend(node.clients)
            guards.extend(node.guards)
            waitables.extend(node.waitables)
        return subs, timers, services, clients, guards, waitables

    def wake(self) -> None:
        # rclpy nodes call this on every entity they create or destroy.
        self._dirty = True
        super().wake()

    def add_node(self, node: Any) -> bool:
        self._dirty = True
        return super().add_node(node)

    def remove_node(self, node: Any) -> None:
        self._dirty = True
        super().remove_node(node)

    def _refresh(self) -> None:
        """Rebuild the wait set when an entity was added or removed (ids of all entities as key)."""
        if not self._dirty and self._wait_set is not None:
            return
        self._dirty = False
        groups = self._entities()
        key = tuple(id(e) for group in groups for e in group) + (len(self.get_nodes()),)
        if key == self._key and self._wait_set is not None:
            return
        self._release()
        subs, timers, services, clients, guards, waitables = groups
        stack = ExitStack()
        try:
            # Entering a handle keeps it alive while it is in the wait set (rclpy destroys entities
            # only once they are no longer in use).
            live: list[list[Any]] = []
            for group in (subs, timers, services, clients, guards):
                kept = []
                for entity in group:
                    try:
                        stack.enter_context(entity.handle)
                    except Exception:  # noqa: BLE001 - destroyed meanwhile (InvalidHandle)
                        continue
                    kept.append(entity)
                live.append(kept)
            kept_waitables = []
            events = 0
            extra = [0, 0, 0, 0, 0]
            for waitable in waitables:
                try:
                    stack.enter_context(waitable)
                except Exception:  # noqa: BLE001
                    continue
                n = waitable.get_num_entities()
                extra[0] += n.num_subscriptions
                extra[1] += n.num_guard_conditions
                extra[2] += n.num_timers
                extra[3] += n.num_clients
                extra[4] += n.num_services
                events += n.num_events
                kept_waitables.append(waitable)
            own = [g for g in (self._guard, self._sigint_gc) if g is not None]
            for gc in own:
                stack.enter_context(gc.handle)
            stack.enter_context(self._context.handle)
            self._subs, self._timers, self._services, self._clients, self._guards = live
            self._own_guards = own
            self._waitables = kept_waitables
            self._wait_set = _rclpy.WaitSet(
                len(self._subs) + extra[0],
                len(self._guards) + len(own) + extra[1],
                len(self._timers) + extra[2],
                len(self._clients) + extra[3],
                len(self._services) + extra[4],
                events,
                self._context.handle,
            )
        except BaseException:
            stack.close()
            raise
        self._stack = stack
        self._key = key

    def _release(self) -> None:
        if self._stack is not None:
            self._stack.close()
        self._stack = None
        self._wait_set = None
        self._key = None

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        # The entities stay in use while a spinning thread may be inside wait(): that thread releases
        # them when it returns (releasing them under a running rcl_wait would free what it reads).
        with self._spin_lock:
            if not self._spinning:
                self._release()
        return done

    # ------------------------------------------------------------------ spinning
    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._spin_once(timeout_sec)

    def spin_once_until_future_complete(self, future: Any, timeout_sec: Any = None) -> None:
        # spin_until_future_complete (the base class) already made the future wake this executor.
        self._spin_once(getattr(timeout_sec, "timeout", timeout_sec))

    def _run_tasks(self) -> bool:
        with self._tasks_lock:
            tasks = [t for t in self._tasks if not t[0].done()]
            self._tasks = tasks
        ran = False
        for task, _entity, _node in tasks:
            if not task.executing() and not task.done():
                task()
                # Only a task that finished counts: one still awaiting a future must not keep the
                # executor from waiting (it would spin hot and never dispatch what completes it).
                ran = ran or task.done()
                if task.exception() is not None:
                    raise task.exception()
        if ran:
            with self._tasks_lock:
                self._tasks = [t for t in self._tasks if not t[0].done()]
        return ran

    def _call(self, callback: Any, *args: Any, reply: Any = None) -> Any:
        result = callback(*args)
        if inspect.iscoroutine(result):
            # An async callback: run it as rclpy would, as a task of this executor (resumed at each
            # wake-up until done); ``reply`` gets its return value (a service's deferred response).
            coro = result
            if reply is not None:

                async def replying() -> None:
                    reply(await result)

                coro = replying()
            task = Task(coro, executor=self)
            with self._tasks_lock:
                self._tasks.append((task, None, None))
            task()
            if task.exception() is not None:
                raise task.exception()
            return None
        return result

    def _spin_once(self, timeout_sec: float | None) -> None:
        with self._spin_lock:
            if self._is_shutdown:
                self._release()
                return
            self._spinning = True
        try:
            self._wait_and_dispatch(timeout_sec)
        finally:
            with self._spin_lock:
                self._spinning = False
                if self._is_shutdown:
                    self._release()

    def _wait_and_dispatch(self, timeout_sec: float | None) -> None:
        if not self._context.ok():
            raise ExternalShutdownException()
        if self._run_tasks():
            return
        self._refresh()
        ws = self._wait_set
        ws.clear_entities()
        for sub in self._subs:
            ws.add_subscription(sub.handle)
        for gc in self._guards:
            if gc._executor_triggered:
                gc.trigger()  # triggered but not yet handled: keep it ready
            ws.add_guard_condition(gc.handle)
        for gc in self._own_guards:
            ws.add_guard_condition(gc.handle)
        for tmr in self._timers:
            ws.add_timer(tmr.handle)
        for cli in self._clients:
            ws.add_client(cli.handle)
        services = self._services
        if services:
            now = time.monotonic()
            left = self._next_service_poll - now
            if left <= 0.0:
                self._next_service_poll = now + SERVICE_POLL_PERIOD
                for srv in services:
                    ws.add_service(srv.handle)
            elif timeout_sec is None or timeout_sec < 0 or timeout_sec > left:
                timeout_sec = left  # wake for the next poll of the services
        for waitable in self._waitables:
            waitable.add_to_wait_set(ws)
        try:
            ws.wait(timeout_sec_to_nsec(timeout_sec))
        except ShutdownException:
            return
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        self._dispatch(ws)

    def _dispatch(self, ws: Any) -> None:
        ready_waitables = [w for w in self._waitables if w.is_ready(ws)]
        timers = ws.get_ready_entities("timer")
        if timers:
            for tmr in self._timers:
                if tmr.handle.pointer in timers and tmr.handle.is_timer_ready():
                    tmr.handle.call_timer()
                    self._call(tmr.callback)
        subs = ws.get_ready_entities("subscription")
        if subs:
            for sub in self._subs:
                if sub.handle.pointer not in subs:
                    continue
                handle, msg_type, raw, callback = sub.handle, sub.msg_type, sub.raw, sub.callback
                message_only = sub._callback_type is _MESSAGE_ONLY
                while True:
                    taken = handle.take_message(msg_type, raw)
                    if taken is None:
                        break
                    if message_only:
                        self._call(callback, taken[0])
                    else:
                        self._call(callback, *taken)
        guards = ws.get_ready_entities("guard_condition")
        if guards:
            for gc in self._guards:
                if gc.handle.pointer in guards or gc._executor_triggered:
                    gc._executor_triggered = False
                    if gc.callback is not None:
                        self._call(gc.callback)
        services = ws.get_ready_entities("service")
        if services:
            for srv in self._services:
                if srv.handle.pointer not in services:
                    continue
                request, header = srv.handle.service_take_request(srv.srv_type.Request)
                if header is None:
                    continue
                response = self._call(
                    srv.callback,
                    request,
                    srv.srv_type.Response(),
                    reply=lambda r, srv=srv, header=header: srv.send_response(r, header),
                )
                if response is not None:
                    srv.send_response(response, header)
        clients = ws.get_ready_entities("client")
        if clients:
            for cli in self._clients:
                if cli.handle.pointer not in clients:
                    continue
                header, response = cli.handle.take_response(cli.srv_type.Response)
                if header is None:
                    continue
                try:
                    future = cli.get_pending_request(header.request_id.sequence_number)
                except KeyError:
                    continue  # cancelled
                future._set_executor(self)
                future.set_result(response)
        for waitable in ready_waitables:
            data = waitable.take_data()
            for future in getattr(waitable, "_futures", ()):
                future._set_executor(self)
            task = Task(waitable.execute, (data,), executor=self)
            task()
            if task.exception() is not None:
                raise task.exception()
        self._run_tasks()
