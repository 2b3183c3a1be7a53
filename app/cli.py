"""The ``fsunav`` command. Each group lives in its own module under ``app/commands``."""

from __future__ import annotations

import typer

from app.commands import cerebellum, evaluate, scene, serve, vlm

cli = typer.Typer(
    name="fsunav",
    help="FSUNav: zero-shot goal navigation (cerebrum + cerebellum) and its mission console.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
cli.add_typer(scene.app, name="scene", help="Generate, render and import scenes.")
cli.add_typer(scene.episodes_app, name="episodes", help="Generate navigation episodes.")
cli.add_typer(vlm.app, name="vlm", help="Check a real VLM server.")
cli.add_typer(cerebellum.app, name="cerebellum", help="Train and benchmark the local planner.")
cli.command("eval")(evaluate.eval_command)
cli.command("serve")(serve.serve_command)


def main() -> None:
    cli()


if __name__ == "__main__":
    main()
