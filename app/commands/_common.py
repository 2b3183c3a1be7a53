"""Shared CLI helpers: one-line errors for user mistakes, never a traceback."""

from __future__ import annotations

import sys
from typing import NoReturn

import typer


def fail(message: str, code: int = 2) -> NoReturn:
    """Print a one-line error and exit non-zero."""
    typer.secho(f"error: {message}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code)


def parse_seed_range(text: str) -> range:
    """'A:B' (B exclusive) or a single integer -> range; a clear error otherwise."""
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            lo, hi = int(a), int(b)
        else:
            lo = int(text)
            hi = lo + 1
    except ValueError:
        fail(f"bad seed range {text!r}: use A:B (B exclusive), e.g. 0:10")
    if lo < 0 or hi <= lo:
        fail(f"bad seed range {text!r}: need 0 <= A < B")
    return range(lo, hi)


def info(message: str) -> None:
    print(message, file=sys.stderr)
