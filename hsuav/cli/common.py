"""The shared `hsuav` Typer app, its sub-apps, and the one place errors become messages.

Commands live in hsuav/cli/<subject>.py and register themselves on these objects; hsuav.cli
imports every module of that package. Heavy imports stay inside the command functions so that
`hsuav --help` starts fast.

Errors are turned into messages here, for every command at once (:class:`HsuavGroup`):

- :class:`hsuav.errors.HsuavError` (InputError, SetupError, RunError and every module's error
  class derived from them) and :class:`OSError` (a missing or unwritable file): one line
  ``error: <file>: <problem>`` on stderr, exit code 1;
- anything else is a bug in hsuav: one line naming the exception and where it was raised, a hint
  to file it, exit code 70; the full traceback only with ``hsuav --debug ...`` or ``HSUAV_DEBUG=1``.

Commands therefore raise the library's errors and do not catch them; :func:`fail` is for problems
the command itself finds (conflicting options).
"""

from __future__ import annotations

import errno
import os
import sys
import traceback

import click
import typer
from rich.console import Console
from typer.core import TyperGroup


def _click_modules() -> list:
    """click itself and the copy typer runs its parser on: typer >= 0.20 vendors click as
    typer._click, whose exceptions (NoSuchOption, BadParameter, Exit, ...) are not the installed
    click's classes, so a handler that names only one of them misses the other's."""
    mods = [click]
    try:
        from typer import _click as vendored
    except ImportError:
        return mods
    return mods + [vendored] if vendored is not click else mods


_CLICK = _click_modules()
_USAGE_ERRORS = tuple(m.exceptions.ClickException for m in _CLICK)
_EXITS = tuple(
    c for m in _CLICK for c in (getattr(m.exceptions, n, None) for n in ("Exit", "Abort")) if c
)

DEBUG_ENV = "HSUAV_DEBUG"
BUG_EXIT_CODE = 70  # sysexits EX_SOFTWARE: an internal error, told apart from bad input (1)

console = Console()
err = Console(stderr=True)


def _print_error(msg: str) -> None:
    from rich.text import Text

    # soft_wrap: one line per error, whole file paths stay greppable; Text: no markup parsing
    err.print(Text("error: ", style="bold red") + Text(msg), soft_wrap=True)


def fail(msg: str, code: int = 1) -> None:
    """Print one readable error line (no traceback) and exit with `code`."""
    _print_error(" ".join(str(msg).split()))  # one line even for a multi-line message
    raise typer.Exit(code)


def known_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean bad input or a missing resource (the central handler reports them)."""
    from hsuav.errors import HsuavError

    return (HsuavError, OSError)


def error_line(exc: BaseException) -> str:
    """The one-line message for an expected error (HsuavError or OSError)."""
    if isinstance(exc, OSError) and not _is_hsuav_error(exc):
        what = exc.strerror or str(exc) or type(exc).__name__
        return f"{exc.filename}: {what}" if exc.filename else what
    return " ".join(str(exc).split()) or type(exc).__name__


def _is_hsuav_error(exc: BaseException) -> bool:
    from hsuav.errors import HsuavError

    return isinstance(exc, HsuavError)


def _where(exc: BaseException) -> str:
    """file:line of the innermost frame inside hsuav (else the innermost frame)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [
        f
        for f in frames
        if f"{os.sep}hsuav{os.sep}" in f.filename or "site-packages" not in f.filename
    ]
    f = (ours or frames or [None])[-1]
    return f"{os.path.basename(f.filename)}:{f.lineno}" if f else "?"


def report_bug(exc: BaseException, debug: bool) -> None:
    """An exception hsuav did not raise on purpose: one line, a hint to file it, exit 70."""
    _print_error(
        f"internal error (a bug in hsuav, not in your input): {type(exc).__name__}: "
        f"{' '.join(str(exc).split())} [at {_where(exc)}]"
    )
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    else:
        err.print(
            "please file an issue with this line and the command you ran; "
            f"rerun with `hsuav --debug ...` or {DEBUG_ENV}=1 for the full traceback",
            soft_wrap=True,
            markup=False,
        )


class HsuavGroup(TyperGroup):
    """The top-level command group: runs the chosen command and reports what escapes it."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except (typer.Exit, typer.Abort, *_EXITS):
            raise
        except _USAGE_ERRORS:
            raise  # usage errors (an unknown option, a bad value): click prints them, exit 2
        except Exception as exc:
            debug = bool(ctx.params.get("debug")) or os.environ.get(DEBUG_ENV, "") not in ("", "0")
            if isinstance(exc, OSError) and exc.errno == errno.EPIPE:
                raise  # typer's main handles a closed stdout (`hsuav ... | head`)
            if isinstance(exc, known_errors()):
                _print_error(error_line(exc))
                if debug:
                    traceback.print_exception(exc, file=sys.stderr)
                raise typer.Exit(1) from None
            report_bug(exc, debug)
            raise typer.Exit(BUG_EXIT_CODE) from None


app = typer.Typer(
    cls=HsuavGroup,
    help="hsuav: hyperspectral low-altitude UAV tracking benchmark.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root(
    debug: bool = typer.Option(
        False, "--debug", help=f"show the full traceback of an error (or set {DEBUG_ENV}=1)"
    ),
) -> None:
    """hsuav: hyperspectral low-altitude UAV tracking benchmark."""


sensor_app = typer.Typer(help="The spectral camera model.", no_args_is_help=True)
export_app = typer.Typer(help="Export a dataset to another layout.", no_args_is_help=True)
import_app = typer.Typer(help="Import another layout as a dataset.", no_args_is_help=True)
app.add_typer(sensor_app, name="sensor")
app.add_typer(export_app, name="export")
app.add_typer(import_app, name="import")


def parse_size(size: str) -> tuple[int, int]:
    """'409x217' -> (409, 217)."""
    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError:
        fail(f"--size must look like 409x217, got {size!r}")
    if w < 4 or h < 4:
        fail(f"--size {size}: each side must be at least 4 pixels")
    return w, h
