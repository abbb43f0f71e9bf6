"""The executor a node of this package spins: environment variable ``FUZZYPI_EXECUTOR``.

``single`` (the default, also when unset or empty): rclpy's ``SingleThreadedExecutor``.
``events``: rclpy's ``rclpy.experimental.EventsExecutor`` (C++ event queue; experimental in Jazzy,
measured by benchmarks/bench_graph.py). Anything else is refused.

Two limits of the EventsExecutor of rclpy 7.1, measured here: ``spin()`` and ``spin_once()`` with
no timeout busy-wait at 100 % CPU inside C++ and never come back to Python, so Ctrl-C and SIGTERM
are not seen (``spin`` below bounds each ``spin_once`` instead: idle CPU ~1 %, SIGINT stops it);
and a subscription callback that takes the message info (``callback(msg, info)``) fails with
``SystemError: null argument to internal routine``, so a node with one cannot use it.
"""

from __future__ import annotations

import os

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node

from fuzzypi_control.errors import ExecutorChoiceError

EXECUTOR_ENV = 'FUZZYPI_EXECUTOR'
EXECUTOR_CHOICES = ('single', 'events')
SPIN_TIMEOUT = 0.1  # s: the longest a Ctrl-C waits with the EventsExecutor


def executor_choice() -> str:
    """The executor ``FUZZYPI_EXECUTOR`` asks for (``single`` when unset)."""
    choice = os.environ.get(EXECUTOR_ENV, '').strip().lower() or 'single'
    if choice not in EXECUTOR_CHOICES:
        raise ExecutorChoiceError(
            f'{EXECUTOR_ENV} must be one of {", ".join(EXECUTOR_CHOICES)}, got {choice!r}'
        )
    return choice


def make_executor() -> Executor:
    """A new executor of the kind ``FUZZYPI_EXECUTOR`` asks for, on the default context."""
    if executor_choice() == 'events':
        from rclpy.experimental import EventsExecutor  # only imported when asked for

        return EventsExecutor()
    return SingleThreadedExecutor()


def spin(node: Node, executor: Executor) -> None:
    """``rclpy.spin(node, executor)``; with the EventsExecutor, ``spin_once`` with a timeout."""
    if isinstance(executor, SingleThreadedExecutor):
        rclpy.spin(node, executor)
        return
    executor.add_node(node)
    try:
        while executor.context.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    finally:
        executor.remove_node(node)
