"""The simulator's simulation_interfaces services (the set Gazebo, Isaac Sim and O3DE offer) and its
/sim/reset: play, pause, step, stop, reset and the features, as a collaborator of
:class:`bore_sim.simulator_node.SimulatorNode`.

It owns the play/pause/stop state and the ticks a paused simulator was asked to step; the node owns
the world, the lockstep barrier and the start. Before the node steps a tick it asks :meth:`hold_tick`
(paused, no step asked: the tick's commands are kept, and play or a step makes it later); after a
tick it reports it to :meth:`tick_done`, which answers the step requests that are complete. The state
is published latched on /sim/simulation_state on every change: the gait and the controllers hold
their wall-time watchdogs while it is paused or stopped (no state then is not a lost simulator).

A reset goes back to tick 0, so it is refused while a gait runs on the graph (the gait and the
controllers keep their mission and ticks). In lockstep a tick is made by the five controllers'
commands: a step with none of them connected is refused at once instead of never being answered.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from bore_common.node_common import SIMULATION_STATE_TOPIC, no_pub_events
from bore_common.qos import LATCHED_QOS
from bore_description.params import MODULES
from rclpy.task import Future
from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
from simulation_interfaces.srv import (
    GetSimulationState,
    GetSimulatorFeatures,
    ResetSimulation,
    SetSimulationState,
    StepSimulation,
)
from std_srvs.srv import Trigger

if TYPE_CHECKING:
    from bore_sim.simulator_node import SimulatorNode

#: What the simulator supports of simulation_interfaces (GetSimulatorFeatures).
FEATURES = (
    SimulatorFeatures.SIMULATION_RESET,
    SimulatorFeatures.SIMULATION_RESET_TIME,
    SimulatorFeatures.SIMULATION_RESET_STATE,
    SimulatorFeatures.SIMULATION_STATE_GETTING,
    SimulatorFeatures.SIMULATION_STATE_SETTING,
    SimulatorFeatures.SIMULATION_STATE_PAUSE,
    SimulatorFeatures.STEP_SIMULATION_SINGLE,
    SimulatorFeatures.STEP_SIMULATION_MULTIPLE,
)


class SimulationServices:
    """Play, pause, step and stop of one simulator node, and the services that drive them."""

    def __init__(self, node: SimulatorNode) -> None:
        self.node = node
        self.paused = False
        self.quitting = False
        self.stopped = False  # reset to tick 0 by SetSimulationState(STOPPED)
        self.steps_left = 0  # ticks a paused simulator may still advance (StepSimulation)
        self.held: list[str] | None = None  # a paused lockstep tick whose commands are all in
        self._step_waiters: list[tuple[int, Future]] = []
        self._announced = -1
        node.create_service(Trigger, "/sim/reset", self._on_reset)
        node.create_service(StepSimulation, "/sim/step_simulation", self._on_step_simulation)
        node.create_service(GetSimulationState, "/sim/get_simulation_state", self._on_get_state)
        node.create_service(SetSimulationState, "/sim/set_simulation_state", self._on_set_state)
        node.create_service(ResetSimulation, "/sim/reset_simulation", self._on_reset_simulation)
        node.create_service(GetSimulatorFeatures, "/sim/get_simulator_features", self._on_get_features)
        self.pub_state = node.create_publisher(
            SimulationState, SIMULATION_STATE_TOPIC, LATCHED_QOS, event_callbacks=no_pub_events()
        )

    # ------------------------------------------------------------------ the node's side

    def state(self) -> int:
        """The simulation_interfaces state (SimulationState.STATE_*)."""
        if not self.node.start_requested or self.stopped:
            return SimulationState.STATE_STOPPED
        return SimulationState.STATE_PAUSED if self.paused else SimulationState.STATE_PLAYING

    def announce(self) -> None:
        """Publish the state if it changed."""
        state = self.state()
        if state != self._announced:
            self._announced = state
            self.pub_state.publish(SimulationState(state=state))

    def waiting(self) -> bool:
        """Paused with no step asked for: no tick is to be made now (real time)."""
        return self.paused and self.steps_left == 0

    def hold_tick(self, timed_out: list[str]) -> bool:
        """Before a tick is stepped: True if it must wait (paused, no step asked for); its commands
        are in, and play or a step makes it (``timed_out``: the modules it timed out for)."""
        if not self.paused:
            return False
        if self.steps_left == 0:
            self.held = timed_out
            return True
        self.steps_left -= 1
        return False

    def tick_done(self, tick: int, finished: bool) -> None:
        """After a tick: answer the step requests it completes (all of them once finished)."""
        for target, waiter in [w for w in self._step_waiters if w[0] <= tick or finished]:
            self._step_waiters.remove((target, waiter))
            waiter.set_result(target <= tick)

    def clear(self) -> None:
        """The world went back to tick 0: no held tick, no steps; the open step requests fail."""
        self.held = None
        self.steps_left = 0
        for _target, waiter in self._step_waiters:
            waiter.set_result(False)
        self._step_waiters.clear()

    def reset_refused(self) -> str:
        """Why a reset to tick 0 is refused now ("": it is not). The gait and the controllers keep
        their mission (gait state, cycles, ticks answered) and do not go back with the world, so a
        reset under a gait would contradict them: refused while a gait publishes activations."""
        if self.node.count_publishers("/gait/activation") == 0:
            return ""
        return (
            "refused: a gait is running on this graph (/gait/activation has a publisher); the gait and "
            "the controllers keep their mission and ticks, a world reset would contradict them; start a "
            "new mission instead (bringup), or reset a simulator without a gait"
        )

    def _make_held_tick(self) -> None:
        if self.held is not None:
            held, self.held = self.held, None
            self.node.advance(held)

    def _resume(self, pause: bool) -> None:
        """Play or pause; a stopped simulator starts (in lockstep once the graph is complete)."""
        self.paused = pause
        if not self.node.start_requested:
            self.node.begin()
        elif not pause:
            self._make_held_tick()

    def _step_missing(self) -> str:
        """Why a step cannot be made here ("": it can). In lockstep a tick is made by the five
        controllers' commands: with none of them there, a step would never end, so it is refused at
        once; before the start the graph must be complete (the start waits for it)."""
        node = self.node
        if node.clock_mode != "lockstep":
            return ""
        absent = [m for m in MODULES if node.sub_cmd[m].get_publisher_count() == 0]
        if len(absent) == len(MODULES):
            return (
                "no controller is connected (no publisher on /<module>/command): in lockstep each tick is "
                "made by their commands; start them, or run the simulator with clock_mode:=realtime"
            )
        if absent and not node.started and node.wait_for_graph:
            return f"not started: waiting for the controllers of {absent} (in lockstep each tick needs them)"
        return ""

    # ------------------------------------------------------------------ services

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        refused = self.reset_refused()
        if refused:
            response.success, response.message = False, refused
            return response
        self.node.reset()
        response.success = True
        response.message = "simulation reset to tick 0"
        return response

    def _on_get_state(
        self, request: GetSimulationState.Request, response: GetSimulationState.Response
    ) -> GetSimulationState.Response:
        response.state.state = self.state()
        response.result.result = Result.OK
        return response

    def _on_set_state(
        self, request: SetSimulationState.Request, response: SetSimulationState.Response
    ) -> SetSimulationState.Response:
        target, now = request.state.state, self.state()
        r = response.result
        r.result = Result.OK
        if target == now:
            r.result = SetSimulationState.Response.ALREADY_IN_TARGET_STATE
        elif target == SimulationState.STATE_PLAYING:
            self.stopped = False
            self._resume(pause=False)
        elif target == SimulationState.STATE_PAUSED:
            self.stopped = False
            self._resume(pause=True)
        elif target == SimulationState.STATE_STOPPED and self.reset_refused():
            r.result = Result.OPERATION_FAILED
            r.error_message = "stopped = reset to tick 0, " + self.reset_refused()
        elif target == SimulationState.STATE_STOPPED:
            # stopped = paused at tick 0 (the initial state, published again)
            self.paused = True
            self.stopped = True
            self.node.reset()
        elif target == SimulationState.STATE_QUITTING:
            self.quitting = True
            self.node.finish()
        else:
            r.result = Result.FEATURE_UNSUPPORTED
            r.error_message = f"unknown state {target}"
        self.announce()
        return response

    async def _on_step_simulation(
        self, request: StepSimulation.Request, response: StepSimulation.Response
    ) -> StepSimulation.Response:
        # Answered when the N-th tick is done: the callback awaits a future the ticks complete,
        # while the executor goes on dispatching the controllers' commands that make those ticks.
        r = response.result
        if self.state() == SimulationState.STATE_PLAYING:
            r.result = Result.OPERATION_FAILED
            r.error_message = "the simulation is playing: pause it first (SetSimulationState)"
            return response
        if self.node.finished:
            r.result = Result.OPERATION_FAILED
            r.error_message = "max_sim_time reached"
            return response
        n = int(request.steps)
        if n == 0:
            r.result = Result.OK
            return response
        missing = self._step_missing()
        if missing:
            r.result = Result.OPERATION_FAILED
            r.error_message = missing
            return response
        if not self.node.start_requested:  # stopped: start paused, then step
            self.paused = True
            self.node.begin()
        self.stopped = False
        self.announce()
        self.steps_left += n
        waiter = Future()
        self._step_waiters.append((self.node.world.tick + self.steps_left, waiter))
        self._make_held_tick()
        ok = await waiter
        r.result = Result.OK if ok else Result.OPERATION_FAILED
        r.error_message = "" if ok else "reset or stopped before the steps were done"
        return response

    def _on_reset_simulation(
        self, request: ResetSimulation.Request, response: ResetSimulation.Response
    ) -> ResetSimulation.Response:
        # Every scope resets the whole world (time and state); nothing is ever spawned.
        refused = self.reset_refused()
        if refused:
            response.result.result = Result.OPERATION_FAILED
            response.result.error_message = refused
            return response
        self.node.reset()
        response.result.result = Result.OK
        self.announce()
        return response

    def _on_get_features(
        self, request: GetSimulatorFeatures.Request, response: GetSimulatorFeatures.Response
    ) -> GetSimulatorFeatures.Response:
        response.features.features = list(FEATURES)
        response.features.custom_info = (
            f"bore_sim PyBullet simulator, {self.node.clock_mode}; a step is one control tick "
            f"({1.0 / self.node.control_rate:g} s); services under /sim"
        )
        return response
