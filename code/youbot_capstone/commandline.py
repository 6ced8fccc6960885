"""What every command-line entry point shares: one-line usage errors and the net under a command.

``OneLineParser`` is argparse whose usage errors are one line, ``error: <message>``, exit status 2;
``fail`` prints such a line; ``run_guarded(func, args)`` runs a command so that any ``UserError`` is
one line with its exit status, and Ctrl-C says no output was left half-written.  ``youbot-capstone``
(``cli``) and the stand-alone replay entry point (``python -m youbot_capstone.physics.cli``) both
use them, so neither imports the other.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
from collections.abc import Callable
from typing import Any

from .errors import UserError, safe_text

__all__ = ["EXIT_USAGE", "NEGATIVE_NUMBER", "UsageError", "OneLineParser", "fail", "run_guarded"]

EXIT_USAGE = 2
EXIT_BROKEN_PIPE = 141  #: 128 + SIGPIPE: what a shell reports for a tool whose reader went away
#: An argument argparse must take as a value, not an option, although it starts with "-": a negative
#: number in any notation Python's float() reads (-1, -.5, -1e-3, -inf, -nan), or a list of them
#: separated by commas or semicolons (``--tse-initial -1e-3,0,1,0``).  argparse's own pattern knows
#: only -1 and -0.5.
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan"
NEGATIVE_NUMBER = re.compile(rf"^-(?:{_NUMBER})(?:[,;\s]+[+-]?(?:{_NUMBER}))*[,;]?$", re.IGNORECASE)


class UsageError(UserError):
    """A user error the CLI reports as one line and exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line, ``error: <message>`` (no usage block), and exit 2.

    The usage is one ``--help`` away; the contract everywhere here is one line on stderr.

    ``add_arguments(parser)``, when given, adds the arguments the first time the parser parses:
    a subcommand's module is then imported only when that subcommand runs.
    """

    def __init__(self, *args: Any, add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._add_arguments = add_arguments
        self._negative_number_matcher = NEGATIVE_NUMBER  # -1e-3 and -inf are values (no option looks so)

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:  # type: ignore[override]
        if self._add_arguments is not None:
            add, self._add_arguments = self._add_arguments, None
            add(self)
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> None:  # type: ignore[override]
        prog = self.prog.removeprefix("youbot-capstone").strip()
        fail(f"{prog}: {message}" if prog else message)
        raise SystemExit(EXIT_USAGE)


def fail(message: object, status: int = EXIT_USAGE) -> int:
    """Print ``error: <message>`` as one line on stderr (user text made safe) and return ``status``."""
    print(f"error: {safe_text(message)}", file=sys.stderr, flush=True)
    return status


def run_guarded(func: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """``func(args)``, with any ``UserError`` as one line and its exit status, Ctrl-C as status 130."""
    try:
        return int(func(args))
    except UserError as exc:  # the net under every command: any user error is one line
        return fail(str(exc), exc.exit_status)
    except KeyboardInterrupt:
        print("interrupted: no output file was left half-written", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout stopped (``| head``): end quietly, as Unix tools do
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's last flush does not fail again
        return EXIT_BROKEN_PIPE
