"""How the commands reach the library: :mod:`soadwa_cli.api` imported when a command needs it
(so that --version and -h stay fast), and the kernels compiled before a command that runs them."""

from __future__ import annotations

from soadwa_cli.cli.console import note


def load_api():
    """The library (imported when a command needs it, so that --version and -h stay fast)."""
    from soadwa_cli import api

    return api


def ensure_compiled() -> None:
    """Compile the kernels first if this installation has not yet (one line says so, once)."""
    from soadwa_cli import warmup

    warmup.warm_up(note)
