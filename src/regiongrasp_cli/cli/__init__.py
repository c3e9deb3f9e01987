"""The `regiongrasp` command line: a Typer app whose commands are thin wrappers over the library.

Each command lives in its own module here and is registered below. Heavy imports (torch,
trimesh, pybullet) happen inside command bodies so that `--help` and usage errors stay fast.
"""

from __future__ import annotations

import sys

import typer

from regiongrasp_cli import __version__
from regiongrasp_cli.cli import _common
from regiongrasp_cli.cli.assemble import assemble
from regiongrasp_cli.cli.generate import generate
from regiongrasp_cli.cli.hand import hand
from regiongrasp_cli.cli.info import info
from regiongrasp_cli.cli.merge import merge
from regiongrasp_cli.cli.metrics import metrics
from regiongrasp_cli.cli.objects import objects_app
from regiongrasp_cli.cli.pretrain import pretrain
from regiongrasp_cli.cli.region import region
from regiongrasp_cli.cli.render import render
from regiongrasp_cli.cli.synth import synth
from regiongrasp_cli.cli.train import train
from regiongrasp_cli.cli.view import view


def _new_app() -> typer.Typer:
    return typer.Typer(
        name="regiongrasp",
        help="Region-controllable hand grasp generation: give a mesh and a point, get hand grasps.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode="markdown",  # reflows docstring lines into paragraphs
        context_settings={"help_option_names": ["-h", "--help"]},
    )


app = _new_app()


def _version(value: bool) -> None:
    if value:
        typer.echo(f"regiongrasp {__version__}")
        raise typer.Exit()


def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show full tracebacks on errors."),
) -> None:
    """Region-controllable hand grasp generation."""
    _common.STATE.debug = debug or _common.STATE.debug



# In pipeline order: what most users run first comes first in --help.
COMMANDS = {"generate": generate, "region": region, "hand": hand, "objects": objects_app, "synth": synth,
            "assemble": assemble, "merge": merge, "pretrain": pretrain, "train": train, "metrics": metrics, "view": view, "render": render, "info": info}


def _register(target: typer.Typer, names) -> typer.Typer:
    target.callback()(_root)
    for name in names:
        command = COMMANDS[name]
        if isinstance(command, typer.Typer):
            target.add_typer(command, name=name)
        else:
            target.command()(command)
    return target


_register(app, COMMANDS)


def _app_for(args: list[str]) -> typer.Typer:
    """The app to run `args` with: for `regiongrasp COMMAND ...` one holding that command alone
    (the same command, options and messages), as Typer builds the parameters of every
    registered command before it parses (about 0.02 s of each `generate`); else the whole app
    (no command, options before it, `--help`, a name that is not a command)."""
    if not args or args[0] not in COMMANDS:
        return app
    return _register(_new_app(), [args[0]])


def _usage_error_types() -> tuple[type[BaseException], ...]:
    """Click's exception base, wherever this Typer version keeps click (vendored since 0.2x)."""
    types: list[type[BaseException]] = []
    try:
        from typer.exceptions import TyperException

        types.append(TyperException)
    except ImportError:  # older Typer
        pass
    try:
        import click

        types.append(click.ClickException)
    except ImportError:
        pass
    return tuple(types)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: one-line errors, exit 2 for usage errors, 130 on Ctrl-C."""
    args = sys.argv[1:] if argv is None else list(argv)
    if "--debug" in args:
        _common.STATE.debug = True
    _common.catch_termination()
    try:
        result = _app_for(args)(args=args, prog_name="regiongrasp", standalone_mode=False)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        print("error: interrupted (SIGINT); nothing half-written was kept", file=sys.stderr)
        sys.exit(130)
    except _common.Terminated as exc:
        print(f"error: stopped by {exc.name}; nothing half-written was kept", file=sys.stderr)
        sys.exit(128 + exc.signum)
    except _usage_error_types() as exc:
        if _common.STATE.debug:
            raise
        message = " ".join(exc.format_message().split())
        if message:  # an empty one means help was already shown (no arguments)
            print(f"error: {message} (see --help)", file=sys.stderr)
        sys.exit(getattr(exc, "exit_code", 2))
    sys.exit(result if isinstance(result, int) else 0)
