"""The ``headforge`` command line.

Each command lives in its own module under ``pipeline/commands_*.py`` and registers itself
on :data:`app`.  Heavy libraries are imported inside the commands, so ``--help`` is fast.
User errors (:class:`headmodel.errors.InputError`) end in one line on stderr and exit 2.
"""

from __future__ import annotations

import importlib
import signal
import sys

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="HeadForge: personalized MPEG-4 talking heads from scans and photos.")


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            print(f"headforge {version('headforge')}")
        except PackageNotFoundError:            # run from a source tree that is not installed
            print("headforge (not installed)")
        raise typer.Exit()


@app.callback()
def _root(show_version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                            help="print the version and exit")) -> None:
    """HeadForge: personalized MPEG-4 talking heads from scans and photos."""
    # A callback keeps typer in sub-command mode even while only one command exists
    # (otherwise `headforge show X` would read "show" as X).


# defined before the command modules are imported: they use them
def log(msg: str) -> None:
    """A command's progress or result line, on stderr (stdout stays for data)."""
    print(msg, file=sys.stderr, flush=True)


def warn(msg: str) -> None:
    log(f"headforge: warning: {msg}")


COMMAND_MODULES = (
    "pipeline.commands_build",     # fit, build, batch, demo
    "pipeline.commands_model",     # show
    "pipeline.commands_play",      # pose, animate, sheet
    "pipeline.commands_eval",      # evaluate
    "pipeline.commands_synth",     # synth
    "pipeline.commands_export",    # export
    "pipeline.commands_view",      # view
    "pipeline.commands_say",       # say
    "pipeline.commands_inspect",   # inspect
    "pipeline.commands_guide",     # grid-guide
)

for _mod in COMMAND_MODULES:
    importlib.import_module(_mod)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # a user reads "headforge: warning: <what>", not the source line that raised it; a
    # library's numeric or deprecation warning keeps its kind and place, to be traceable
    where = "" if issubclass(category, UserWarning) else f" ({category.__name__}, {filename}:{lineno})"
    if file is None:
        warn(f"{message}{where}")
    else:
        print(f"headforge: warning: {message}{where}", file=file)


def _click_exceptions():
    """The click exceptions module typer raises from (recent typer vendors its own click)."""
    try:
        from typer._click import exceptions
    except ImportError:
        from click import exceptions
    return exceptions


def main() -> None:
    import warnings

    from pipeline.failure_lines import install_signal_handlers, stop_retrying

    warnings.showwarning = _one_line_warning
    install_signal_handlers()
    try:
        _run_app()
    finally:
        stop_retrying()


def _run_app() -> None:
    """The app with every way out turned into one line and its exit status."""
    from headmodel.errors import InputError
    from headmodel.stop_request import stop_requested
    from pipeline.failure_lines import Terminated, os_error_line, signal_exit_status

    click_errors = _click_exceptions()
    try:
        code = app(standalone_mode=False)
    except InputError as e:
        print(f"headforge: error: {e}", file=sys.stderr)
        sys.exit(2)
    except OSError as e:                      # the machine's refusal (disk full, permissions, ...)
        print(f"headforge: error: {os_error_line(e)}", file=sys.stderr)
        sys.exit(2)
    except Terminated as e:                   # temporaries were removed on the way out
        print(f"headforge: {e}", file=sys.stderr)
        sys.exit(signal_exit_status(e.signum))
    except KeyboardInterrupt:
        print("headforge: interrupted", file=sys.stderr)
        sys.exit(130)
    except click_errors.NoArgsIsHelpError as e:
        e.show()                              # `headforge` or `headforge pose` alone: its help
        sys.exit(e.exit_code)
    except click_errors.UsageError as e:
        # one line like every other bad input, not typer's framed box
        where = e.ctx.command_path if e.ctx is not None else "headforge"
        print(f"headforge: error: {e.format_message()} (see {where} --help)", file=sys.stderr)
        sys.exit(e.exit_code)
    except click_errors.ClickException as e:
        print(f"headforge: error: {e.format_message()}", file=sys.stderr)
        sys.exit(e.exit_code)
    except typer.Abort as e:                  # typer's own (recent typer: not in its click)
        if isinstance(e.__cause__, KeyboardInterrupt):   # click turns Ctrl-C into Abort
            print("headforge: interrupted", file=sys.stderr)
            sys.exit(130)
        print("headforge: aborted", file=sys.stderr)
        sys.exit(1)
    if code == 130:                           # typer's answer to Ctrl-C (KeyboardInterrupt)
        print("headforge: interrupted", file=sys.stderr)
    elif (signum := stop_requested()) is not None:  # a stop whose exception Python swallowed
        print(f"headforge: {Terminated(signum) if signum != signal.SIGINT else 'interrupted'}", file=sys.stderr)
        sys.exit(signal_exit_status(signum))
    sys.exit(code if isinstance(code, int) else 0)

