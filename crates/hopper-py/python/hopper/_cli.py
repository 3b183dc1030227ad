"""The ``hopper`` console script of the wheel: the clap command line compiled into
:mod:`hopper._hopper`, the same code as the cargo-built ``hopper`` binary."""

from __future__ import annotations

import sys

from ._hopper import _cli_main


def main() -> int:
    """Runs ``hopper`` on ``sys.argv[1:]`` and returns its exit status (the script's
    ``sys.exit``); the program is named ``hopper`` whatever the script's path."""
    # Python may have buffered output of its own; the CLI writes to the same descriptors.
    sys.stdout.flush()
    sys.stderr.flush()
    return _cli_main(["hopper", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
