"""What the commands print: a rich console for stdout or stderr (plain when piped), one-line
notes on stderr, JSON on stdout, and the progress of a run on stderr."""

from __future__ import annotations

import json
import sys
import time

from rich.console import Console


def make_console(stderr: bool) -> Console:
    """A console for this moment's stdout/stderr: on a terminal as rich makes it; piped, with no
    wrapping, colour or highlighting."""
    probe = Console(stderr=stderr)
    if probe.is_terminal:
        return Console(stderr=stderr, highlight=False)
    return Console(stderr=stderr, highlight=False, soft_wrap=True, width=100_000, no_color=True)


def note(message: str) -> None:
    make_console(True).print(message, markup=False, soft_wrap=True)


def print_json(obj) -> None:
    from soadwa_cli.fileio import strict_json

    sys.stdout.write(json.dumps(strict_json(obj), indent=2, allow_nan=False, default=str) + "\n")
    sys.stdout.flush()


class ProgressReport:
    """Progress on stderr: a rich bar on a terminal, else a plain line every 10 % or 30 s."""

    def __init__(self, every_s: float = 30.0):
        self.console = make_console(True)
        self.every_s = every_s
        self.bar = None
        self.tasks: dict[str, int] = {}
        self.plain: dict[str, tuple[int, float]] = {}  # label -> (last decile printed, time of last line)
        self.t0 = time.monotonic()

    def __enter__(self) -> "ProgressReport":
        if self.console.is_terminal:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                TimeElapsedColumn(), console=self.console, transient=False)
            self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def update(self, label: str, done: int, total: int) -> None:
        if self.bar is not None:
            if label not in self.tasks:
                self.tasks[label] = self.bar.add_task(label, total=total)
            self.bar.update(self.tasks[label], completed=done, total=total)
            return
        now = time.monotonic()
        decile = 10 * done // total if total else 10
        last_decile, last_t = self.plain.get(label, (-1, now))
        if decile > last_decile or now - last_t >= self.every_s or (done == total and last_decile < 10):
            self.plain[label] = (decile, now)
            pct = 100 * done // total if total else 100
            self.console.print(f"{label}: {done}/{total} trials ({pct} %), {now - self.t0:.0f} s", markup=False)
