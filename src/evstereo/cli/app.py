"""The typer application that every command module registers on."""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from typing import Annotated

import typer

from evstereo import __version__

app = typer.Typer(
    name="evstereo",
    help="Intensity-event stereo: read recordings, simulate, train without labels, predict "
    "disparity, align events to the intensity camera.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
StereoPrecisionOption = Annotated[
    str,
    typer.Option(
        "--precision",
        help="float32, or bfloat16 (the net and its reconstructor under bfloat16: faster on "
        "CPUs with AVX-512 BF16 or AMX, slower elsewhere; within a fraction of a pixel of "
        "float32).",
    ),
]
"""The ``--precision`` option of ``predict`` and ``predict-recording``."""

_invocation: list[str] = []


def set_invocation(args: Sequence[str]) -> None:
    """Remember the arguments :func:`evstereo.cli.main` was called with."""
    _invocation[:] = list(args)


def command_line() -> str:
    """The command as the user gave it (``evstereo`` and the arguments), for model cards and
    result files."""
    return shlex.join(["evstereo", *_invocation])


eval_app = typer.Typer(help="Evaluate models against ground truth.", no_args_is_help=True)
app.add_typer(eval_app, name="eval")


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"evstereo {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version."
        ),
    ] = False,
) -> None:
    """evstereo command line."""
