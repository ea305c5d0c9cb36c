"""The ``marc`` command: one argparse program and its commands (``run``, ``check``,
``compare``, ``sweep``, ``study``, ``plot``, ``view``, ``export``, ``calibrate``, ``budget``,
``frf``, ``certify``, ``schema``).

Exit status: 0 success; 1 a controller's run failed or an expectation missed, or a file
could not be used (an OS error, a corrupt, empty or cut log or summary, a run with nothing
to plot or show); 2 bad input (the scenario, an override, the plant parameters, a path that
is not a run folder). Errors are one line ``marc: error: ...`` on stderr, no traceback.

Each command imports what it needs when it runs (MuJoCo, matplotlib, meshcat, Dask), so
``marc --help``, ``marc --version`` and ``marc schema`` start at once.
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
from typing import Sequence

from marc._version import __version__
from marc.cli import (analysis_commands, export_command, file_commands, run_commands,
                      study_commands, sweep_command, uncertainty_command)
from marc.cli.common import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from marc.system.terminal import printable

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    """The ``marc`` program's argument parser, every command on it.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = argparse.ArgumentParser(
        prog="marc",
        description="Virtual test bench for multirate adaptive robust control of a tilting "
                    "table: MuJoCo two-motor bench and the ideal model of eq. 2.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  marc run scenarios/table3_bench.yaml --plot      the paper's Table 3 (bench)\n"
               "  marc export runs/table3_bench --format csv       its series as CSV files\n"
               "  marc compare scenarios/table3_bench.yaml         the same on bench and eq. 2\n"
               "  marc check scenarios/*.yaml                      every study's expectations\n"
               "  marc sweep sweeps/degradation.yaml               200 points on every core\n"
               "  marc study studies/table3.yaml                   Table 3 over the hardware\n"
               "  marc view runs/table3_bench --html run.html      a replay to share\n\n"
               "Units are SI (rad, s, N m); scenario keys: marc schema.\n"
               "Exit status: 0 fine, 1 a run failed or an expectation missed, 2 bad input.")
    p.add_argument("--version", action="version", version=f"marc {__version__}")
    sub = p.add_subparsers(required=True, metavar="COMMAND")
    run_commands.register(sub)
    sweep_command.register(sub)
    uncertainty_command.register(sub)
    file_commands.register(sub)
    export_command.register(sub)
    study_commands.register(sub)
    analysis_commands.register(sub)
    p_schema = sub.add_parser(
        "schema", help="print a file format: the scenario's keys (default), a sweep's, "
                       "a study's, summary.json's or the log's",
        description="Print a format marc reads or writes as Markdown, generated from the "
                    "records that define it: scenario (every key: dotted path, type, default, "
                    "SI unit, meaning, check and bounds), sweep, study, summary (summary.json's "
                    "records), summary.json (its JSON Schema) or log (run.mcap's channels "
                    "and fields with units). docs/reference/ holds each.")
    p_schema.add_argument("page", nargs="?", default="scenario",
                          choices=("scenario", "sweep", "study", "summary", "summary.json", "log"),
                          help="the format (default: scenario)")
    p_schema.set_defaults(func=_cmd_schema)
    return p


def _cmd_schema(args: argparse.Namespace) -> int:
    from marc.cli.reference import render
    print(render(args.page), end="")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``marc`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when None.

    Returns
    -------
    int
        Exit status.
    """
    try:
        args = parser().parse_args(argv)    # inside: a Ctrl-C while argparse loads is one line
        return args.func(args)      # the command's _cmd_*, set by its subparser
    except BrokenPipeError:
        # the reader of stdout went away (``marc run ... | head -1``): say so once and keep
        # the interpreter from complaining again when it flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        print("marc: error: stdout: Broken pipe (the program reading it has exited)",
              file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt as exc:
        # a second Ctrl-C (within a millisecond, say) must not interrupt the exit: Python's
        # threading shutdown would print its traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        partial = getattr(exc, "marc_partial", None)
        print("marc: interrupted" + (f"; the partial results are in {partial} (an earlier "
                                     f"complete run there, if any, is untouched)"
                                     if partial else ""),
              file=sys.stderr)
        return 130
    except Exception as exc:
        if _interrupted(exc):       # Ctrl-C inside an import: ImportError, caused by it
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            print("marc: interrupted", file=sys.stderr)
            return 130
        status = _status(exc)
        if status is None:
            raise
        return status


def _interrupted(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among the causes of ``exc`` (an extension module whose
    initialization Ctrl-C interrupted raises ImportError from it)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _status(exc: Exception) -> int | None:
    """Print the one line of a failure marc knows and return its exit status; None for
    anything else (a bug: its traceback is the report)."""
    if _raised(exc, "marc.typed.build", "InputError",          # ScenarioError
               "marc.sim.description", "PlantError", "marc.results.stored", "RunInputError"):
        print(f"marc: error: {printable(exc)}", file=sys.stderr)
        return EXIT_USAGE
    if _raised(exc, "marc.results.mcap_file", "RunFileError",
               "marc.runs.folders", "RunFolderError"):
        print(f"marc: error: {printable(exc)}", file=sys.stderr)
        return EXIT_FAILED
    if isinstance(exc, OSError) and exc.errno == errno.EBADF and exc.filename is None:
        closed = [name for fd, name in ((1, "stdout"), (2, "stderr"), (0, "stdin"))
                  if not _is_open(fd)]
        print(f"marc: error: {', '.join(closed) or 'a file'}: Bad file descriptor (closed "
              f"while marc ran: by a controller's code?)", file=sys.stderr)
        return EXIT_FAILED
    if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
        removed = getattr(exc, "marc_removed", None)
        where = f" writing {exc.filename}" if exc.filename is not None else ""
        print(f"marc: error: the disk is full (No space left on device){where}"
              + (f"; the partial run {removed} was removed to free its space (an earlier "
                 f"complete run there is untouched)" if removed else ""), file=sys.stderr)
        return EXIT_FAILED
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"marc: error: {printable(where)}{printable(exc.strerror or exc)}",
              file=sys.stderr)
        return EXIT_FAILED
    return None


def _is_open(fd: int) -> bool:
    """Whether the file descriptor ``fd`` is open."""
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True
def _raised(exc: Exception, *where: str) -> bool:
    """Whether ``exc`` is one of the classes named as (module, class) pairs; a module not
    imported yet cannot have raised it, and is not imported for the question (importing
    marc's stages takes seconds on a loaded machine)."""
    pairs = zip(where[::2], where[1::2])
    return any(isinstance(exc, getattr(sys.modules[m], c)) for m, c in pairs
               if m in sys.modules)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
