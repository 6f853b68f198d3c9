"""Shared rclpy plumbing of the CLI verbs: a private hidden node, bounded waits, one-line errors.

The discovery-range default is applied by the package ``__init__`` before rclpy is imported.
"""
from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.exceptions import NameValidationException
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import HIDDEN_NODE_PREFIX, Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

# Without a ros2 daemon every call discovers the graph from scratch; Fast DDS sometimes learns
# about a peer only at that peer's next participant announcement (every 3 s by default).
WAIT_TIMEOUT = 5.0
DISCOVERY_TIME = 3.5
_POLL = 0.05

Verb = Callable[[argparse.Namespace], int]


class CliError(Exception):
    """A failure printed as one line on stderr; the command exits with status 1."""


def absolute_node_name(name: str) -> str:
    """Return ``name`` (``node``, ``/node``, ``ns/node/``) as a fully qualified node name."""
    name = name.strip().rstrip('/')
    return name if name.startswith('/') else f'/{name}'


def add_timeout_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--timeout N``: how long to wait for ``what`` to appear in the graph."""
    parser.add_argument(
        '--timeout', metavar='N', type=float, default=WAIT_TIMEOUT,
        help=f'Wait for N seconds until {what} becomes available (default: %(default)s)')


def add_spin_time_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--spin-time S``: how long to collect discovery data before listing the graph."""
    parser.add_argument(
        '--spin-time', metavar='S', type=float, default=DISCOVERY_TIME,
        help='Spin time in seconds to wait for discovery (default: %(default)s)')


class Session:
    """A hidden node in a private context, and the executor that spins it."""

    def __init__(self, node: Node, executor: SingleThreadedExecutor) -> None:
        self.node = node
        self.executor = executor

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``predicate()`` holds or ``timeout`` seconds pass; return whether it held."""
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            self.executor.spin_once(timeout_sec=min(_POLL, remaining))
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin (process callbacks and graph events) for ``seconds``."""
        self.wait_for(lambda: False, seconds)

    def result(self, future: Future, timeout: float, what: str) -> Any:
        """Spin until ``future`` completes and return its result, or raise :class:`CliError`."""
        if not self.wait_for(future.done, timeout):
            raise CliError(f'{what} timed out')
        if future.exception() is not None:
            raise CliError(f'{what} failed: {future.exception()}')
        return future.result()

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Fully qualified names of the discovered nodes, sorted."""
        return sorted(
            ns + ('' if ns.endswith('/') else '/') + name
            for name, ns in self.node.get_node_names_and_namespaces()
            if name and (include_hidden or not name.startswith(HIDDEN_NODE_PREFIX)))

    def require_node(self, name: str, timeout: float) -> str:
        """Wait for node ``name`` to be discovered and return its full name."""
        full_name = absolute_node_name(name)
        if not self.wait_for(lambda: full_name in self.node_names(include_hidden=True), timeout):
            raise CliError('Node not found')
        return full_name


@contextmanager
def session() -> Iterator[Session]:
    """Initialise a private rclpy context with one hidden node; tear everything down after."""
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(
            f'{HIDDEN_NODE_PREFIX}ptsmc_cli_{os.getpid()}', context=context,
            use_global_arguments=False, enable_rosout=False, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            yield Session(node, executor)
        finally:
            executor.shutdown()
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def fail(message: str) -> int:
    """Print ``message`` as one line on stderr and return the failure exit status."""
    print(message.splitlines()[0] if message else 'Failed', file=sys.stderr)
    return 1


def guarded(verb: Verb, *, interrupted: int = 130) -> Verb:
    """Wrap ``verb``: errors become one stderr line (status 1), Ctrl-C returns ``interrupted``."""
    @functools.wraps(verb)
    def run(args: argparse.Namespace) -> int:
        try:
            return verb(args)
        except (CliError, NameValidationException, rclpy_implementation.RCLError) as error:
            return fail(str(error))
        except KeyboardInterrupt:
            return interrupted
        except BrokenPipeError:
            # The reader went away (e.g. `| head`): stop quietly, also at interpreter exit.
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
    return run
