"""The CLI entry point run in the test process (no subprocess start-up): for the tests whose point
is the exit status and the lines printed, not the console script."""

from __future__ import annotations

import contextlib
import io
import sys


def main_in_process(args: list[str]) -> tuple[int, str, str]:
    """`soadwa args` through :func:`soadwa_cli.cli.main` in this process: (exit status, stdout, stderr)."""
    from soadwa_cli import cli

    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["soadwa", *args]  # what a manifest records as the command line
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                cli.main(args)
            except SystemExit as exc:
                return int(exc.code or 0), out.getvalue(), err.getvalue()
    finally:
        sys.argv = argv
    raise AssertionError("main() did not exit")
