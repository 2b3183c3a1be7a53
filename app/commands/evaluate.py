"""fsunav eval (to be filled in)."""

from __future__ import annotations

import typer


def eval_command() -> None:
    """Run a benchmark split and print the paper-style table."""
    typer.echo("not built yet")
    raise typer.Exit(1)
