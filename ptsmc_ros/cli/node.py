"""``ptsmc node``: list the nodes in the ROS graph."""
from __future__ import annotations

import argparse
import sys

from ptsmc_ros.cli._ros import add_spin_time_argument, guarded, session


def _list(args: argparse.Namespace) -> int:
    with session() as s:
        s.spin_for(args.spin_time)
        names = [name for name in s.node_names(include_hidden=args.all)
                 if name != s.node.get_fully_qualified_name()]
    if args.count_nodes:
        print(len(names))
        return 0
    if len(set(names)) < len(names):
        print('WARNING: Be aware that there are nodes in the graph that share an exact name, '
              'which can have unintended side effects.', file=sys.stderr)
    for name in names:
        print(name)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``node`` command and its verbs."""
    command = subparsers.add_parser(
        'node', help='Various node related sub-commands',
        description='Various node related sub-commands')
    verbs = command.add_subparsers(dest='verb', metavar='VERB', required=True)

    parser = verbs.add_parser('list', help='Output a list of available nodes')
    parser.add_argument(
        '-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    parser.add_argument(
        '-c', '--count-nodes', '--count', action='store_true',
        help='Only display the number of nodes discovered')
    add_spin_time_argument(parser)
    parser.set_defaults(func=guarded(_list))
