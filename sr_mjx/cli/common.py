"""Argument helpers shared by the command groups."""
from __future__ import annotations

import argparse


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default after its help line."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (exit status 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_parser(sub, name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
    """A subcommand whose help lists each option's default."""
    return sub.add_parser(name, help=help, description=description or help, formatter_class=HelpFormatter)


def integer(lo: int | None = None, hi: int | None = None):
    """An argparse type: an integer within [lo, hi]."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{v} is outside [{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]")
        return v
    return parse


def number(lo: float, hi: float, unit: str = ""):
    """An argparse type: a finite number within (lo, hi] (``lo`` excluded: sizes and time limits)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (lo < v <= hi):
            raise argparse.ArgumentTypeError(f"{text} {unit} is outside ({lo}, {hi}] {unit}".replace("  ", " "))
        return v
    return parse


SEED = integer(0, 2**31 - 1)


def add_source_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ycb-root", default=None, metavar="DIR",
                   help="YCB directory in the official layout (or set SR_MJX_YCB_ROOT); unset: the built-in proxies")
    p.add_argument("--source", default="auto", choices=["auto", "ycb", "proxy"],
                   help="object geometry source: auto = ycb when a YCB directory is given, else proxy")


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of text")


def add_robot(p: argparse.ArgumentParser, default: str | None = "fetch", help: str = "robot") -> None:
    p.add_argument("--robot", default=default, choices=["fetch", "panda"], help=help)
