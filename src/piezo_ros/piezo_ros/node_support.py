# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What every node's ROS plumbing shares: the main() life cycle and /diagnostics messages.

rclpy and diagnostic_msgs are imported inside the functions, so the core stays importable
(and testable) without ROS.
"""
from __future__ import annotations

import sys

from piezo_hysteresis._checks import ModelError

OK, WARN, ERROR = 0, 1, 2   # diagnostic_msgs/DiagnosticStatus levels


def status(name: str, hardware_id: str, level: int, message: str, values: dict):
    """A DiagnosticStatus with every value as a string."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    return DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def compensator_status_name(axis: str) -> str:
    """The compensator's DiagnosticStatus name for ``axis``: what it publishes under and what a
    restarted planner looks for (its ``samples`` value: the next sample it will command).
    """
    return f"piezo_compensator: axis {axis}"


def publish_diagnostics(node, publisher, statuses) -> None:
    """Publish one stamped DiagnosticArray on ``publisher``."""
    from diagnostic_msgs.msg import DiagnosticArray
    array = DiagnosticArray(status=list(statuses))
    array.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(array)


class KeyedLog:
    """A core object's ``log(level, key, text)`` on a node's logger, throttled per key.

    rclpy throttles by call site; reports from a core object all come through one, so here
    each key (a kind of event: "desired gap", "silence") has its own ``period`` [s].
    Errors and the key "" (one message per event) are never throttled.
    """

    def __init__(self, node, period: float = 5.0):
        import time
        self._logger, self._period, self._clock = node.get_logger(), float(period), time.monotonic
        self._last: dict[str, float] = {}

    def __call__(self, level: str, key: str, text: str) -> None:
        if key and level != "error":
            now = self._clock()
            if now - self._last.get(key, -1e18) < self._period:
                return
            self._last[key] = now
        # One call per severity: rclpy refuses a call site whose severity changes.
        if level == "info":
            self._logger.info(text)
        elif level == "warning":
            self._logger.warning(text)
        else:
            self._logger.error(text)


#: Environment variable choosing the nodes' executor: ``single`` (default, rclpy's
#: SingleThreadedExecutor) or ``events`` (rclpy.experimental.EventsExecutor, Jazzy's
#: experimental C++ executor); measured side by side in docs/benchmarks.md.
EXECUTOR_VARIABLE = "PIEZO_EXECUTOR"


def make_executor():
    """The executor ``PIEZO_EXECUTOR`` names (a :class:`ModelError` for an unknown one)."""
    import os

    kind = os.environ.get(EXECUTOR_VARIABLE, "single")
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    raise ModelError(f"{EXECUTOR_VARIABLE}={kind!r}: choose single or events")


def spin_once(executor, timeout_sec: float) -> None:
    """One wake-up of ``executor`` (rclpy's EventsExecutor too: in rclpy 7.1 (Jazzy) its
    ``spin()`` never calls a timer -- a plain node with a 0.2 s timer ticked 0 times in 2 s
    of ``spin()`` and 10 times in 2 s of ``spin_once`` calls -- so every node spins by
    ``spin_once``).
    """
    executor.spin_once(timeout_sec=timeout_sec)


def run_node(factory, name: str, args=None, spin=None) -> int:
    """``rclpy.init``, build the node, spin until a SIGINT or SIGTERM, and always clean up.

    rclpy's own signal handlers are not installed: on SIGINT they shut the context down
    while a callback may still be running, and one that publishes then fails ("publisher's
    context is invalid"). Here a signal only asks to stop; the node stops between two
    callbacks, is destroyed, and the context is shut down after it. A :class:`ModelError`
    from the factory (bad parameters) ends with exit code 2 and one line on stderr. The node
    spins on one executor (:func:`make_executor`) for its life; ``spin(node, executor,
    stopping)`` replaces the loop for nodes with their own (``stopping()``: a signal came).
    """
    own = None if spin is None else (lambda nodes, executor, stopping: spin(nodes[name], executor, stopping))
    return run_nodes([(name, factory)], name, args, spin=own)


def run_nodes(factories, name: str, args=None, spin=None) -> int:
    """:func:`run_node` for several nodes in one process on one executor (a composed loop).

    ``factories``: ``[(key, factory), ...]``, built in that order and destroyed in the
    reverse one; ``spin(nodes, executor, stopping)`` gets them as ``{key: node}``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from piezo_ros.stopping import StopRequest

    stop = StopRequest()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: dict = {}
    try:
        executor = make_executor()
        for key, factory in factories:
            if stop:
                break                 # (a node's start-up takes seconds: a Ctrl-C meanwhile ends it)
            nodes[key] = factory()
            executor.add_node(nodes[key])

        def stopping() -> bool:
            return bool(stop) or not rclpy.ok()
        if spin is None:
            while not stopping():
                spin_once(executor, 0.1)
        elif len(nodes) == len(factories):
            # Also when the stop came since the last node was built: its own loop sees it and
            # does what it must before the end (the recorder drains what is on its way; a
            # signal right after a publisher's last message had closed its bag with none of them).
            spin(nodes, executor, stopping)
    except ModelError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.ignore_further()         # (a second Ctrl-C must not interrupt the clean-up)
        for node in reversed(list(nodes.values())):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def axis_topics(node, axis: str):
    """The topic naming of a per-axis node: in a namespace (``/x/compensator``, the ROS way:
    remappable, several axes side by side) its topics are relative (``command`` is
    ``/x/command``); in the root namespace the axis is their prefix (``x/command``), so a
    plain ``ros2 run`` uses the same topics. Raises :class:`ModelError` if the namespace
    names another axis than the ``axis`` parameter.
    """
    from piezo_hysteresis.sim.stage import AXES
    namespace = node.get_namespace()
    last = namespace.rstrip("/").rsplit("/", 1)[-1]
    if last in AXES and last != axis:
        raise ModelError(f"{node.get_fully_qualified_name()} is in the namespace of axis {last} but has "
                         f"axis = {axis!r}: set axis:={last} or move it")
    return (lambda name: name) if namespace != "/" else (lambda name: f"{axis}/{name}")


def resolve_node_name(node, name: str) -> str:
    """``name`` as a fully qualified node name, relative ones in ``node``'s namespace (as ROS resolves)."""
    if name.startswith("/"):
        return name
    return node.get_namespace().rstrip("/") + "/" + name


def _fixed_names(node) -> set:
    """The names of ``node``'s parameters declared writable but fixed while it runs (empty lists:
    see :func:`declare`); the first call installs the callback that refuses changing them.
    """
    fixed = getattr(node, "_piezo_fixed_parameters", None)
    if fixed is None:
        from rcl_interfaces.msg import SetParametersResult
        fixed = node._piezo_fixed_parameters = set()

        def refuse(parameters):
            names = [prm.name for prm in parameters if prm.name in fixed]
            return SetParametersResult(successful=not names, reason=f"{', '.join(names)}: fixed while the node runs"
                                       if names else "")
        node.add_on_set_parameters_callback(refuse)
    return fixed


def declare(node, specs) -> dict:
    """Declare ``specs`` on an rclpy node with descriptors and ranges; return checked values.

    Raises :class:`ModelError` naming the parameter when a value is out of range. Every
    parameter has a value once declared (``ros2 param dump`` and ``get`` answer for all):
    an empty list, which has no ROS type of its own, is declared a string array and set to
    [] (writable for that, and held fixed by a callback unless it is live).
    """
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter

    values = {}
    for spec in specs:
        if node.has_parameter(spec.name):
            # Declared by an earlier configure that failed (a lifecycle node tried again): re-check.
            values[spec.name] = spec.check(node.get_parameter(spec.name).value)
            continue
        empty_list = isinstance(spec.default, (list, tuple)) and not spec.default
        descriptor = ParameterDescriptor(description=spec.description + (" (retunable while running)" if spec.live
                                                                          else ""),
                                         read_only=not (spec.live or empty_list))
        if spec.choices:
            descriptor.additional_constraints = "one of: " + ", ".join(map(str, spec.choices))
        if isinstance(spec.default, float):
            descriptor.dynamic_typing = True  # accept "3" for 3.0 from YAML; checked below
            if spec.min is not None:
                descriptor.floating_point_range = [FloatingPointRange(from_value=float(spec.min),
                                                                      to_value=float(spec.max))]
        elif isinstance(spec.default, int) and not isinstance(spec.default, bool) and spec.min is not None:
            descriptor.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max), step=1)]
        if empty_list:
            value = node.declare_parameter(spec.name, Parameter.Type.STRING_ARRAY, descriptor).value
            if value is None:       # not given: [] (an unset one leaves `ros2 param dump` empty)
                node.set_parameters([Parameter(spec.name, Parameter.Type.STRING_ARRAY, [])])
                value = []
            if not spec.live:
                _fixed_names(node).add(spec.name)
            value = list(value)
        else:
            value = node.declare_parameter(spec.name, spec.default, descriptor).value
        values[spec.name] = spec.check(value)
    return values


def accept_live_parameters(node, specs, apply) -> None:
    """Let ``ros2 param set`` retune the ``live`` specs of ``node`` (as control_toolbox's PidROS does).

    A request is checked against the specs (range, type, retunable at all), then passed as
    ``{name: value}`` to ``apply``, which changes the node's core object and returns None, or
    the reason it refuses (the parameter keeps its value and the caller sees the reason).
    Call after declaring the parameters.
    """
    from rcl_interfaces.msg import SetParametersResult

    from piezo_hysteresis.runtime.parameters import checked_changes

    def on_set(parameters):
        changes, reason = checked_changes(specs, {prm.name: prm.value for prm in parameters})
        if reason is None:
            reason = apply(changes)
        if reason is None:
            node.get_logger().info("retuned: " + ", ".join(f"{k} = {v!r}" for k, v in changes.items()))
        else:
            node.get_logger().warning(f"parameter change refused: {reason}")
        return SetParametersResult(successful=reason is None, reason=reason or "")

    node.add_on_set_parameters_callback(on_set)
