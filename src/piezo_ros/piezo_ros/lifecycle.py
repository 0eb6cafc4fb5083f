# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Managed (lifecycle) nodes that configure and activate themselves unless told not to.

configure: the parameters are declared and checked, the core object and the endpoints are
built (a bad parameter fails the transition with its reason; with ``autostart`` the node
exits with code 2, as before). activate: data flows. deactivate: the node's input is held --
nothing it receives is acted on, so the amplifier holds its input, and on activation the
gap is handled as any other (the stage simulates the hold, the compensator advances its
state through it). ``autostart`` (default true) runs configure and activate at start, so
``ros2 run``, ``run_loop`` and the launch file need no lifecycle manager; with
``autostart:=false`` the node waits for ``ros2 lifecycle set <node> configure`` and
``activate``. Cleanup is refused (shut the node down and start it again): the nodes' core
objects and endpoints are built once.
"""
from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.parameters import Spec
from piezo_ros.node_support import declare

AUTOSTART = Spec("autostart", True, "Configure and activate at start (false: wait for `ros2 lifecycle set`)")


class ManagedNode(LifecycleNode):
    """A lifecycle node whose subclass implements :meth:`configure` and reads :attr:`active`."""

    #: What deactivation holds, for the log (subclasses say it their way).
    HOLDS = "inputs are not acted on"

    def __init__(self, node_name: str, **node_options):
        super().__init__(node_name, **node_options)
        self._configured = False
        self._failure: ModelError | None = None
        if declare(self, [AUTOSTART])["autostart"]:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise self._failure or ModelError(f"{node_name}: configure failed (see the log)")
            self.trigger_activate()

    def configure(self) -> None:
        """Declare and check the parameters, build the core object and the endpoints."""
        raise NotImplementedError

    def on_configure(self, state) -> TransitionCallbackReturn:
        if self._configured:
            return TransitionCallbackReturn.SUCCESS
        try:
            self.configure()
        except ModelError as exc:
            self._failure = exc
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._configured = True
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.get_logger().info("active")
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.get_logger().info(f"inactive: {self.HOLDS}")
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.get_logger().error("cleanup is not supported: shut the node down and start it again")
        return TransitionCallbackReturn.FAILURE

    @property
    def active(self) -> bool:
        """Whether the node is in the active state (its input callbacks act on what they get)."""
        return self.lifecycle_state == "active"

    @property
    def lifecycle_state(self) -> str:
        """unconfigured, inactive, active or finalized (for /diagnostics)."""
        return self._state_machine.current_state[1]
