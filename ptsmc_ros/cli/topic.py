"""``ptsmc topic``: list topics, echo messages and measure their receive rate."""
from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections import deque
from typing import Any

from rclpy.expand_topic_name import expand_topic_name
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSPresetProfiles, QoSProfile, QoSReliabilityPolicy
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rclpy.validate_full_topic_name import validate_full_topic_name

from ptsmc_ros.cli._ros import WAIT_TIMEOUT, CliError, Session, add_spin_time_argument, guarded, session
from ptsmc_ros.cli.msg_yaml import DEFAULT_TRUNCATE_LENGTH, convert_value, is_message, message_to_csv, message_to_yaml

DEFAULT_WINDOW_SIZE = 10000


def import_message(type_name: str) -> type:
    """Import the class of ``pkg/msg/Type`` (or ``pkg/Type``)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise CliError('The passed message type is invalid')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise CliError(f"Cannot import message type '{type_name}'") from None


def _topic_type(s: Session, topic: str) -> str | None:
    for name, types in s.node.get_topic_names_and_types():
        if name == topic:
            if len(types) > 1:
                raise CliError(
                    f"Cannot echo topic '{topic}', as it contains more than one type: "
                    f"[{', '.join(types)}]")
            return types[0]
    return None


def _resolve(s: Session, topic_name: str) -> str:
    try:
        topic = expand_topic_name(topic_name, s.node.get_name(), s.node.get_namespace())
    except ValueError as error:
        raise CliError(str(error)) from None
    validate_full_topic_name(topic)
    return topic


def _discover_type(s: Session, topic: str, timeout: float) -> str | None:
    """Wait up to ``timeout`` for ``topic`` to appear in the graph; return its type name."""
    found: list[str] = []

    def discovered() -> bool:
        type_name = _topic_type(s, topic)
        if type_name:
            found.append(type_name)
        return bool(found)

    return found[0] if s.wait_for(discovered, timeout) else None


def _profile(short_key: str) -> QoSProfile:
    preset = QoSPresetProfiles.get_from_short_key(short_key)
    return QoSProfile(**{slot[1:]: getattr(preset, slot[1:]) for slot in preset.__slots__})


def choose_qos(s: Session, topic: str, args: argparse.Namespace) -> QoSProfile:
    """Explicit ``--qos-*`` overrides, else the preset adapted to the current publishers."""
    profile = _profile(args.qos_profile)
    overrides = {
        'reliability': args.qos_reliability and QoSReliabilityPolicy.get_from_short_key(
            args.qos_reliability),
        'durability': args.qos_durability and QoSDurabilityPolicy.get_from_short_key(
            args.qos_durability),
        'history': args.qos_history and QoSHistoryPolicy.get_from_short_key(args.qos_history),
        'depth': args.qos_depth,
    }
    if any(value is not None for value in overrides.values()):
        for policy, value in overrides.items():
            if value is not None:
                setattr(profile, policy, value)
        return profile
    publishers = s.node.get_publishers_info_by_topic(topic)
    if not publishers:
        return profile
    reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for p in publishers)
    latched = sum(
        p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    if 0 < reliable < len(publishers):
        print('Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
              'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect '
              'to all publishers', file=sys.stderr)
    if 0 < latched < len(publishers):
        print('Some, but not all, publishers are offering QoSDurabilityPolicy.TRANSIENT_LOCAL. '
              'Falling back to QoSDurabilityPolicy.VOLATILE as it will connect '
              'to all publishers', file=sys.stderr)
    profile.reliability = (QoSReliabilityPolicy.RELIABLE if reliable == len(publishers)
                           else QoSReliabilityPolicy.BEST_EFFORT)
    profile.durability = (QoSDurabilityPolicy.TRANSIENT_LOCAL if latched == len(publishers)
                          else QoSDurabilityPolicy.VOLATILE)
    return profile


def field_path(msg_class: type, field: str | None) -> list[str]:
    """Split ``--field a.b`` and check every part against the message definition."""
    if field is None:
        return []
    path = [part for part in field.split('.') if part]
    if not path:
        raise CliError(f"Invalid field value '{field}'")
    value: Any = msg_class()
    for index, part in enumerate(path):
        if not is_message(value) or part not in value.get_fields_and_field_types():
            raise CliError(f"Invalid field '{field}': no field '{part}' in "
                           f"'{'.'.join([msg_class.__name__] + path[:index])}'")
        value = getattr(value, part)
    return path


def _formatter(args: argparse.Namespace, path: list[str]) -> Any:
    """Build ``msg -> text`` for echo (YAML + ``---``, CSV line, or a selected field)."""
    truncate = None if args.full_length else args.truncate_length
    options = dict(truncate_length=truncate, no_arr=args.no_arr, no_str=args.no_str)

    def render(msg: Any) -> str:
        for part in path:
            msg = getattr(msg, part)
        if not is_message(msg):
            return f'{convert_value(msg, **options)}\n---'
        if args.csv:
            return message_to_csv(msg, **options)
        return message_to_yaml(msg, flow_style=args.flow_style, **options) + '---'
    return render


def _echo(args: argparse.Namespace) -> int:
    limit = 1 if args.once else args.max_count
    started = time.monotonic()
    with session() as s:
        topic = _resolve(s, args.topic_name)
        if args.message_type:
            msg_class = import_message(args.message_type)
        else:
            type_name = _discover_type(
                s, topic, WAIT_TIMEOUT if args.timeout is None else args.timeout)
            if type_name is None:
                raise CliError('Could not determine the type for the passed topic')
            msg_class = import_message(type_name)
        render = _formatter(args, field_path(msg_class, args.field))
        received = 0

        def on_message(msg: Any) -> None:
            nonlocal received
            if limit is None or received < limit:
                received += 1
                print(render(msg), flush=True)

        s.node.create_subscription(msg_class, topic, on_message, choose_qos(s, topic, args))
        done = (lambda: received >= limit) if limit is not None else (lambda: False)
        remaining = math.inf if args.timeout is None else (
            args.timeout - (time.monotonic() - started))
        s.wait_for(done, max(remaining, 0.0))
    if received == 0:
        raise CliError(f'No message received on {topic} within {args.timeout} s')
    return 0


class RateWindow:
    """Receive-time statistics over the last ``size`` inter-arrival intervals (ros2cli hz)."""

    def __init__(self, size: int) -> None:
        self.intervals: deque[int] = deque(maxlen=size)
        self.last: int | None = None
        self.last_report: int | None = None

    def tick(self, now_ns: int) -> None:
        """Record one message received at ``now_ns``."""
        if self.last is None or now_ns < self.last:
            self.intervals.clear()
        else:
            self.intervals.append(now_ns - self.last)
        self.last = now_ns

    def report(self, force: bool = False) -> str | None:
        """The statistics line, once per second of received messages (or now if ``force``)."""
        if not self.intervals or self.last is None:
            return None
        if self.last_report is None and not force:
            self.last_report = self.last
            return None
        if not force and self.last < self.last_report + 1_000_000_000:
            return None
        if force and self.last == self.last_report:
            return None
        self.last_report = self.last
        n = len(self.intervals)
        mean = sum(self.intervals) / n
        std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        rate = 1e9 / mean if mean > 0 else 0.0
        return (f'average rate: {rate:.3f}\n\tmin: {min(self.intervals) * 1e-9:.3f}s '
                f'max: {max(self.intervals) * 1e-9:.3f}s std dev: {std_dev * 1e-9:.5f}s window: {n}')


def _hz(args: argparse.Namespace) -> int:
    deadline = math.inf if args.duration is None else time.monotonic() + args.duration
    window = RateWindow(args.window_size)
    printed = False

    def emit(force: bool = False) -> None:
        nonlocal printed
        line = window.report(force)
        if line:
            printed = True
            print(line, flush=True)

    def keep_reporting() -> bool:
        emit()
        return False

    with session() as s:
        topic = _resolve(s, args.topic_name)
        type_name = _discover_type(s, topic, min(WAIT_TIMEOUT, deadline - time.monotonic()))
        if type_name is None:
            print(f'WARNING: topic [{topic}] does not appear to be published yet',
                  file=sys.stderr)
            type_name = _discover_type(s, topic, max(deadline - time.monotonic(), 0.0))
        if type_name is not None:
            s.node.create_subscription(
                import_message(type_name), topic, lambda _: window.tick(time.monotonic_ns()),
                QoSPresetProfiles.SENSOR_DATA.value, raw=True)
            s.wait_for(keep_reporting, max(deadline - time.monotonic(), 0.0))
    emit(force=True)
    if not printed:
        raise CliError(f'No messages received on {topic}')
    return 0


def _list(args: argparse.Namespace) -> int:
    with session() as s:
        s.spin_for(args.spin_time)
        topics = sorted(
            (name, types) for name, types in s.node.get_topic_names_and_types()
            if args.include_hidden_topics or not topic_or_service_is_hidden(name))
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _add_qos_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--qos-profile', choices=QoSPresetProfiles.short_keys(), default='sensor_data',
        help='Quality of service preset profile to subscribe with (default: %(default)s)')
    parser.add_argument(
        '--qos-depth', metavar='N', type=int,
        help='Queue size setting to subscribe with (overrides depth of --qos-profile)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(),
        help='History of samples setting to subscribe with (overrides --qos-profile)')
    parser.add_argument(
        '--qos-reliability', choices=QoSReliabilityPolicy.short_keys(),
        help='Reliability to subscribe with (overrides --qos-profile; default: adapted to '
             'the publishers)')
    parser.add_argument(
        '--qos-durability', choices=QoSDurabilityPolicy.short_keys(),
        help='Durability to subscribe with (overrides --qos-profile; default: adapted to '
             'the publishers)')


def _non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError('value must be a non-negative integer')
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError('value must be positive')
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``topic`` command and its verbs."""
    command = subparsers.add_parser(
        'topic', help='Various topic related sub-commands',
        description='Various topic related sub-commands')
    verbs = command.add_subparsers(dest='verb', metavar='VERB', required=True)

    parser = verbs.add_parser('list', help='Output a list of available topics')
    parser.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type')
    parser.add_argument(
        '-c', '--count-topics', '--count', action='store_true',
        help='Only display the number of topics discovered')
    parser.add_argument(
        '--include-hidden-topics', '-a', '--all', action='store_true',
        help='Consider hidden topics as well')
    add_spin_time_argument(parser)
    parser.set_defaults(func=guarded(_list))

    parser = verbs.add_parser('echo', help='Output messages from a topic')
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument(
        'message_type', nargs='?',
        help="Type of the ROS message (e.g. 'std_msgs/msg/String'); default: from the graph")
    _add_qos_arguments(parser)
    parser.add_argument(
        '--csv', action='store_true',
        help='Output all recursive fields separated by commas (e.g. for plotting)')
    parser.add_argument(
        '--field', help="Echo a selected field of a message, '.' selects sub-fields "
                        "(e.g. 'header.stamp')")
    parser.add_argument(
        '--full-length', '-f', action='store_true',
        help="Output all elements for arrays, bytes, and strings longer than --truncate-length")
    parser.add_argument(
        '--truncate-length', '-l', type=_non_negative_int, default=DEFAULT_TRUNCATE_LENGTH,
        help='The length to truncate arrays, bytes, and strings to (default: %(default)s)')
    parser.add_argument(
        '--no-arr', action='store_true', help="Don't print array fields of messages")
    parser.add_argument(
        '--no-str', action='store_true', help="Don't print string fields of messages")
    parser.add_argument(
        '--flow-style', action='store_true',
        help='Print collections in the flow style (not available with csv format)')
    count = parser.add_mutually_exclusive_group()
    count.add_argument(
        '--once', action='store_true', help='Print the first message received and then exit')
    count.add_argument(
        '-n', '--max-count', metavar='N', type=_positive_int,
        help='Exit after printing N messages')
    parser.add_argument(
        '--timeout', metavar='S', type=_positive_float,
        help='Stop after S seconds, discovery included; fail if no message arrived')
    parser.set_defaults(func=guarded(_echo, interrupted=0))

    parser = verbs.add_parser('hz', help='Print the average receiving rate to screen')
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument(
        '--window', '-w', dest='window_size', metavar='WINDOW', type=_positive_int,
        default=DEFAULT_WINDOW_SIZE,
        help='window size, in # of messages, for calculating rate (default: %(default)s)')
    parser.add_argument(
        '--duration', metavar='S', type=_positive_float,
        help='Stop after S seconds, printing the final statistics; fail if none')
    parser.set_defaults(func=guarded(_hz, interrupted=0))
