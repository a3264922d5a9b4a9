"""Argument helpers shared by the command groups."""
from __future__ import annotations

import argparse


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default after its help line."""


def add_parser(sub, name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
    """A subcommand whose help lists each option's default."""
    return sub.add_parser(name, help=help, description=description or help, formatter_class=HelpFormatter)


def add_source_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ycb-root", default=None, metavar="DIR",
                   help="YCB directory in the official layout (or set SR_MJX_YCB_ROOT); unset: the built-in proxies")
    p.add_argument("--source", default="auto", choices=["auto", "ycb", "proxy"],
                   help="object geometry source: auto = ycb when a YCB directory is given, else proxy")


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of text")


def add_robot(p: argparse.ArgumentParser, default: str | None = "fetch", help: str = "robot") -> None:
    p.add_argument("--robot", default=default, choices=["fetch", "panda"], help=help)
