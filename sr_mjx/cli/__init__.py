"""``sr-mjx`` command line: a thin layer over the library, one module per command group.

Every command and subcommand has ``--help``; every option's help names its unit and shows its
default. Errors of the project (``SrMjxError``) exit with status 2 and one line on stderr.
"""
from __future__ import annotations

import argparse
import json
import sys

from .. import __version__
from ..common.errors import SrMjxError
from . import bench, grasps, info, plan, reach, scenes
from .common import Parser

GROUPS = (info, reach, plan, grasps, scenes, bench)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="sr-mjx", description="SceneReplica-style tabletop benchmarks in MuJoCo / MJX.")
    parser.add_argument("--version", action="version", version=f"sr_mjx {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command (``argv``, default the process's arguments); the exit status."""
    return _run(build_parser().parse_args(argv))


def _run(args: argparse.Namespace) -> int:
    try:
        result = args.func(args)
    except (SrMjxError, OSError) as exc:  # bad input or an unusable file system: one line, no traceback
        print(f"sr-mjx: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sr-mjx: interrupted", file=sys.stderr)
        return 130
    if getattr(args, "json", False):
        json.dump(result, sys.stdout, indent=1)
        print()
    return 0


def entry() -> int:
    """The ``sr-mjx`` command: ``main`` on the process's arguments, after asking XLA for one host
    device per core when the command's physics backend is MJX (``--backend mjx`` of any command
    but ``reach``, whose ``mjx`` reach map does not split its batches; ``common.mjx_devices``: MJX
    batches are then split over the cores). ``main`` itself, which tests call in-process, leaves
    XLA alone."""
    from ..common.mjx_devices import request_cpu_devices

    args = build_parser().parse_args(sys.argv[1:])
    if getattr(args, "backend", None) == "mjx" and args.command != "reach":
        request_cpu_devices()
    return _run(args)


if __name__ == "__main__":
    sys.exit(entry())
