"""``ptsmc node``: list the nodes of the ROS graph and show what one node offers."""
from __future__ import annotations

import argparse
import sys

from ptsmc_ros.cli.base import add_strategy_arguments, guarded, is_hidden_name
from ptsmc_ros.cli.graph import DISCOVERY_TIME, Graph, node_names, open_graph, split_node_name

NONUNIQUE_WARNING = ('There are {count} nodes in the graph with the exact name "{name}". '
                     'You are seeing information about only one of them.')
#: ``node info`` sections: (title, graph query)
SECTIONS = (('Subscribers', 'subscribers_by_node'), ('Publishers', 'publishers_by_node'),
            ('Service Servers', 'services_by_node'), ('Service Clients', 'clients_by_node'),
            ('Action Servers', 'action_servers_by_node'), ('Action Clients', 'action_clients_by_node'))


def _list(args: argparse.Namespace) -> int:
    with open_graph(args) as graph:
        graph.settle(args.spin_time)
        names = sorted(n.full_name for n in node_names(graph, args.all))
    if args.count_nodes:
        print(len(names))
    elif names:
        if len(set(names)) < len(names):
            print('WARNING: Be aware that there are nodes in the graph that share an exact name, '
                  'which can have unintended side effects.', file=sys.stderr)
        print(*names, sep='\n')
    return 0


def _count(graph: Graph, full_name: str, include_hidden: bool) -> int:
    return [n.full_name for n in node_names(graph, include_hidden)].count(full_name)


def _info(args: argparse.Namespace) -> int | str:
    with open_graph(args) as graph:
        graph.wait_for(lambda: _count(graph, args.node_name, args.include_hidden) > 0,
                       graph.lookup_wait(args.spin_time))
        count = _count(graph, args.node_name, args.include_hidden)
        if count > 1:
            print(NONUNIQUE_WARNING.format(count=count, name=args.node_name), file=sys.stderr)
        if count == 0:
            return f"Unable to find node '{args.node_name}'"
        name, namespace = split_node_name(args.node_name)
        print(args.node_name)
        for title, query in SECTIONS:
            entries = [f"    {entry}: {', '.join(types)}"
                       for entry, types in graph.call(query, name, namespace)
                       if args.include_hidden or not is_hidden_name(entry)]
            print(f'  {title}:')
            print(*entries, sep='\n')
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``node`` command and its verbs."""
    command = subparsers.add_parser(
        'node', help='Various node related sub-commands',
        description='Various node related sub-commands')
    verbs = command.add_subparsers(dest='verb', metavar='VERB', required=True)

    parser = verbs.add_parser('list', help='Output a list of available nodes')
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument(
        '-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    parser.add_argument(
        '-c', '--count-nodes', '--count', action='store_true',
        help='Only display the number of nodes discovered')
    parser.set_defaults(func=guarded(_list))

    parser = verbs.add_parser('info', help='Output information about a node')
    add_strategy_arguments(parser, DISCOVERY_TIME)
    parser.add_argument('node_name', help='Node name to request information')
    parser.add_argument(
        '--include-hidden', action='store_true',
        help='Display hidden topics, services, and actions as well')
    parser.set_defaults(func=guarded(_info))
