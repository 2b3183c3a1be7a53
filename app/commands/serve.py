"""fsunav serve (to be filled in)."""

from __future__ import annotations

import typer


def serve_command() -> None:
    """Start the mission console."""
    typer.echo("not built yet")
    raise typer.Exit(1)
