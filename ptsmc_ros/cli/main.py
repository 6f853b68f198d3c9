"""The ``ptsmc`` command: ``reproduce`` (ROS-free) plus the ROS verbs
``demo``, ``param``, ``topic`` and ``node`` (ros2cli-compatible)."""
from __future__ import annotations

import argparse
import importlib
import sys

from ptsmc_core import cli as core_cli

#: modules exposing ``register(subparsers)``, in help order
VERB_MODULES = ("ptsmc_ros.demo", "ptsmc_ros.cli.param", "ptsmc_ros.cli.topic", "ptsmc_ros.cli.node")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ptsmc", description="Predefined-time sliding-mode control: reproductions, demo and ROS 2 tools."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    core_cli.register(sub)
    for name in VERB_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
