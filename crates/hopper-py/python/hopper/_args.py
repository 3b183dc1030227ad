"""Command-line argument types shared by ``python -m hopper.servo`` and the scripts: each
refuses a bad value with an argparse error naming the flag (exit 2, one line, no traceback),
and :func:`run` turns the errors a command raises on bad input into the same one-line exit."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable


def int_in(flag: str, lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an int in lo..=hi, the error naming the flag."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: expected a whole number") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{flag} = {value}: must be in {lo}..={hi}")
        return value

    return parse


def finite(flag: str, positive: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite float (positive if asked), the error naming the flag."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: expected a number") from None
        if not math.isfinite(value) or (positive and value <= 0):
            kind = "finite positive" if positive else "finite"
            raise argparse.ArgumentTypeError(f"{flag} = {text}: must be a {kind} number")
        return value

    return parse


def seed_range(flag: str, most: int = 1_000_000) -> Callable[[str], range]:
    """An argparse type: ``A:B``, the seeds A..=B (0 ≤ A ≤ B < 2^64, at most ``most`` of them),
    the error naming the flag."""

    def parse(text: str) -> range:
        parts = text.split(":")
        try:
            lo, hi = (int(p) for p in parts)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: expected FIRST:LAST, e.g. 0:99") from None
        if not 0 <= lo <= hi < 2**64:
            raise argparse.ArgumentTypeError(f"{flag} = {text}: needs 0 <= FIRST <= LAST < 2^64")
        if hi - lo + 1 > most:
            raise argparse.ArgumentTypeError(f"{flag} = {text}: {hi - lo + 1} seeds, the limit is {most}")
        return range(lo, hi + 1)

    return parse


def run(main: Callable[[], int]) -> int:
    """Runs a command's ``main``: bad input it raises (``ValueError``, ``TypeError``,
    ``OSError``) is printed as ``error: ...`` with exit status 2, Ctrl-C as exit 130."""
    try:
        return main()
    except (ValueError, TypeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
