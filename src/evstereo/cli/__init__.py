"""The ``evstereo`` command: thin wrappers that parse, call one library function, and report.

Each command group lives in its own module and registers itself on :data:`app` when imported
below. :func:`main` is callable from tests and returns the exit code.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence

import typer

# Command modules register on `app` when imported; keep this list sorted.
from evstereo.cli import adapt as _adapt  # noqa: E402, F401
from evstereo.cli import align as _align  # noqa: E402, F401
from evstereo.cli import convert as _convert  # noqa: E402, F401
from evstereo.cli import convert_stereoblur as _convert_stereoblur  # noqa: E402, F401
from evstereo.cli import deblur as _deblur  # noqa: E402, F401
from evstereo.cli import demo as _demo  # noqa: E402, F401
from evstereo.cli import evaluate as _evaluate  # noqa: E402, F401
from evstereo.cli import export as _export  # noqa: E402, F401
from evstereo.cli import info as _info  # noqa: E402, F401
from evstereo.cli import landscape as _landscape  # noqa: E402, F401
from evstereo.cli import predict as _predict  # noqa: E402, F401
from evstereo.cli import predict_recording as _predict_recording  # noqa: E402, F401
from evstereo.cli import recon as _recon  # noqa: E402, F401
from evstereo.cli import rectify as _rectify  # noqa: E402, F401
from evstereo.cli import simulate as _simulate  # noqa: E402, F401
from evstereo.cli import simulate_video as _simulate_video  # noqa: E402, F401
from evstereo.cli import sync as _sync  # noqa: E402, F401
from evstereo.cli import train as _train  # noqa: E402, F401
from evstereo.cli.app import app, set_invocation
from evstereo.errors import EvStereoError, EvStereoWarning

USER_ERROR_EXIT_CODE = 2


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    """evstereo's own warnings as one ``warning: ...`` line; others as Python shows them."""
    if issubclass(category, EvStereoWarning):
        typer.echo(f"warning: {_one_line(message)}", err=True)
    else:
        _default_show_warning(message, category, filename, lineno, file, line)


_default_show_warning = warnings.showwarning


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``) and return the exit code.

    A user error (an :class:`~evstereo.errors.EvStereoError`, a usage mistake, a file that
    cannot be read or written) prints one ``error: ...`` line on stderr, without a traceback,
    and returns 2; evstereo's warnings (a truncated file) print one ``warning: ...`` line each.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    set_invocation(args)
    with warnings.catch_warnings():
        warnings.simplefilter("always", EvStereoWarning)
        warnings.showwarning = _show_warning
        return _run(args)


def _run(args: list[str]) -> int:
    try:
        result = app(args=args, prog_name="evstereo", standalone_mode=False)
    except typer.Exit as exc:  # --help, --version and commands that stop early
        return int(exc.exit_code)
    except typer.Abort as exc:
        if isinstance(exc.__context__, EOFError):  # click turns an EOFError into Abort
            typer.echo(f"error: a file ended early: {_one_line(exc.__context__)}", err=True)
            return USER_ERROR_EXIT_CODE
        typer.echo("aborted", err=True)
        return 1
    except typer.TyperException as exc:  # usage mistakes: unknown command, bad option, ...
        if type(exc).__name__ == "NoArgsIsHelpError":
            typer.echo(exc.format_message(), err=True)
        else:
            ctx = getattr(exc, "ctx", None)
            where = ctx.command_path if ctx is not None else "evstereo"
            typer.echo(f"error: {exc.format_message()} (see '{where} --help')", err=True)
        return int(getattr(exc, "exit_code", USER_ERROR_EXIT_CODE))
    except EvStereoError as exc:
        typer.echo(f"error: {_one_line(exc)}", err=True)
        return USER_ERROR_EXIT_CODE
    except OSError as exc:  # a file or folder that is missing, unreadable or unwritable
        typer.echo(f"error: {_one_line(exc)}", err=True)
        return USER_ERROR_EXIT_CODE
    return int(result) if isinstance(result, int) and not isinstance(result, bool) else 0


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
