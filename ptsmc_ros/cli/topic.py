"""``ptsmc topic``: list, info, type, find (graph verbs) plus echo, pub, hz, bw and delay."""
from __future__ import annotations

import argparse
from typing import Any

from ptsmc_ros.cli.base import add_strategy_arguments, guarded
from ptsmc_ros.cli.graph import DISCOVERY_TIME, names_and_types, open_graph, types_of


def _topics(args: argparse.Namespace, graph: Any) -> list[list[Any]]:
    graph.settle(args.spin_time)
    return names_and_types(graph, 'topic', args.include_hidden_topics)


def _endpoint_counts(topics: list[list[Any]], counts: list[tuple[int, int]], publishers: bool) -> str:
    """One ``topic list -v`` section (ros2's show_topic_info)."""
    kind = 'publisher' if publishers else 'subscriber'
    text = ('Published' if publishers else 'Subscribed') + ' topics:\n'
    for (name, types), (pubs, subs) in zip(topics, counts):
        count = pubs if publishers else subs
        if count:
            text += f" * {name} [{', '.join(types)}] {count} {kind}{'s' if count > 1 else ''}\n"
    return text


def _list(args: argparse.Namespace) -> int:
    with open_graph(args) as graph:
        topics = _topics(args, graph)
        counts = [(graph.call('count_publishers', name), graph.call('count_subscribers', name))
                  for name, _ in topics] if args.verbose else []
    if args.count_topics:
        print(len(topics))
    elif topics and args.verbose:
        print(_endpoint_counts(topics, counts, publishers=True))
        print(_endpoint_counts(topics, counts, publishers=False))
    else:
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def format_endpoint(info: dict[str, Any]) -> str:
    """A publisher or subscription as rclpy's TopicEndpointInfo prints it (``topic info -v``)."""
    qos = info['qos']
    history = qos['history'] if qos['history'] != 'KEEP_LAST' else f"KEEP_LAST ({qos['depth']})"
    return '\n'.join([
        f"Node name: {info['node_name']}", f"Node namespace: {info['node_namespace']}",
        f"Topic type: {info['topic_type']}", f"Topic type hash: {info['topic_type_hash']}",
        f"Endpoint type: {info['endpoint_type']}", f"GID: {info['gid']}", 'QoS profile:',
        f"  Reliability: {qos['reliability']}", f'  History (Depth): {history}',
        f"  Durability: {qos['durability']}", f"  Lifespan: {qos['lifespan']}",
        f"  Deadline: {qos['deadline']}", f"  Liveliness: {qos['liveliness']}",
        f"  Liveliness lease duration: {qos['liveliness_lease_duration']}"])


def _info(args: argparse.Namespace) -> int | str:
    with open_graph(args) as graph:
        found = [types for name, types in _lookup(args, graph) if name == args.topic_name]
        if not found:
            return f"Unknown topic '{args.topic_name}'"
        end = '\n\n' if args.verbose else '\n'
        types = found[0]
        print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
        for kind, label in (('publishers', 'Publisher'), ('subscribers', 'Subscription')):
            print(f"{label} count: {graph.call(f'count_{kind}', args.topic_name)}", end=end)
            if args.verbose:
                query = 'publishers_info' if kind == 'publishers' else 'subscriptions_info'
                for info in graph.call(query, args.topic_name):
                    print(format_endpoint(info), end=end)
    return 0


def _lookup(args: argparse.Namespace, graph: Any, include_hidden: bool = True) -> list[list[Any]]:
    """The topics; without a daemon, after waiting up to ``--spin-time`` for ``args.topic_name``."""
    types_of(graph, 'topic', args.topic_name, graph.lookup_wait(args.spin_time))
    return names_and_types(graph, 'topic', include_hidden)


def _type(args: argparse.Namespace) -> int:
    with open_graph(args) as graph:
        topics = _lookup(args, graph, args.include_hidden_topics)
    for name, types in topics:
        if name == args.topic_name:
            print(*types, sep='\n')
            return 0
    return 1


def _find(args: argparse.Namespace) -> int:
    with open_graph(args) as graph:
        found = [name for name, types in _topics(args, graph) if args.topic_type in types]
    if args.count_topics:
        print(len(found))
    else:
        for name in found:
            print(name)
    return 0


def _hidden_option(parser: argparse.ArgumentParser, verb: bool = True) -> None:
    """``--include-hidden-topics`` on the command and (repeated, as ros2cli does) on a verb; the verb's
    copy has no default, so it does not reset the command's."""
    parser.add_argument(
        '--include-hidden-topics', action='store_true', default=argparse.SUPPRESS if verb else False,
        help='Consider hidden topics as well')


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``topic`` command and its verbs."""
    from ptsmc_ros.cli import topic_echo, topic_pub, topic_rate

    command = subparsers.add_parser(
        'topic', help='Various topic related sub-commands',
        description='Various topic related sub-commands')
    _hidden_option(command, verb=False)
    verbs = command.add_subparsers(dest='verb', metavar='VERB', required=True)

    parser = verbs.add_parser('list', help='Output a list of available topics')
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type')
    parser.add_argument(
        '-c', '--count-topics', action='store_true',
        help='Only display the number of topics discovered')
    _hidden_option(parser)
    parser.add_argument(
        '-v', '--verbose', action='store_true', help='List full details about each topic')
    parser.set_defaults(func=guarded(_list))

    parser = verbs.add_parser('info', help='Print information about a topic')
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    parser.add_argument(
        '--verbose', '-v', action='store_true',
        help='Prints detailed information like the node name, node namespace, topic type, topic '
             'type hash, GUID, and QoS Profile of the publishers and subscribers to this topic')
    parser.set_defaults(func=guarded(_info))

    parser = verbs.add_parser('type', help="Print a topic's type")
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    parser.set_defaults(func=guarded(_type))

    parser = verbs.add_parser('find', help='Output a list of available topics of a given type')
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument(
        'topic_type', help="Name of the ROS topic type to filter for (e.g. 'std_msg/msg/String')")
    parser.add_argument(
        '-c', '--count-topics', action='store_true',
        help='Only display the number of topics discovered')
    _hidden_option(parser)
    parser.set_defaults(func=guarded(_find))

    topic_echo.register(verbs)
    topic_pub.register(verbs)
    topic_rate.register(verbs)
