"""The ``flexarm`` command line (one console entry point, subcommands).

Each subcommand lives in its own small module exposing

* ``register(subparsers)``: add an ``argparse`` sub-parser and
  ``set_defaults(func=run)``;
* ``run(args) -> int``: do the work, print, return the exit status.

The library's own subcommands are listed in :data:`SUBCOMMANDS`. Other
installed packages add theirs through the entry-point group
``flexarm.commands`` (:data:`ENTRY_POINT_GROUP`): each entry point names a
module with the same two functions (flexarm_bringup registers ``run`` and
``study`` that way), so ``flexarm --help`` lists what is installed and this
package never imports the ROS packages. Modules are imported when the parser
is built, so they must import heavy or optional dependencies lazily inside
``run``.

Errors a user can cause (a bad model file, a non-convergent solve, a missing
file, a bad argument) print ``flexarm: error: <message>`` to stderr and exit
with status 2, without a traceback.
"""
import argparse
import importlib
import importlib.metadata
import sys

from ..errors import ModelError, ConvergenceError, TrajectoryError

#: Subcommand modules, in the order they appear in ``flexarm --help``.
SUBCOMMANDS = [
    ".info",
    ".static",
    ".simulate",
    ".modes",
    ".linearize",
    ".invdyn",
    ".cache",
]

#: Exceptions reported as ``flexarm: error: ...`` with exit status 2.
USER_ERRORS = (ModelError, ConvergenceError, TrajectoryError, FileNotFoundError,
               IsADirectoryError, PermissionError, ValueError)

PROG = "flexarm"

#: Entry-point group through which installed packages add subcommands.
ENTRY_POINT_GROUP = "flexarm.commands"


class CommandError(Exception):
    """A user-facing error raised by a subcommand (bad argument combination...)."""


class _ArgumentError(Exception):
    """argparse's complaint about the command line, re-raised to be printed as one line."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors become ``flexarm: error: [subcommand: ]message``
    (one line, no usage dump, status 2) like every other user error."""

    def error(self, message):
        sub = self.prog[len(PROG):].strip()
        hint = f"see '{self.prog} --help'"
        raise _ArgumentError(f"{sub + ': ' if sub else ''}{message} ({hint})")


def build_parser(plugins=True):
    """The top-level parser with the library's subcommands and, with ``plugins``, those of
    the installed packages (:func:`installed_commands`)."""
    parser = _Parser(
        prog=PROG,
        description="Nonlinear finite-element models of manipulators with flexible links "
                    "(SPACAR method): model information, statics, simulation.")
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        module = importlib.import_module(name, __package__)
        module.register(sub)
    if plugins:
        for module in installed_commands():
            module.register(sub)
    return parser


def installed_commands():
    """Subcommand modules registered by installed packages (group ``flexarm.commands``),
    sorted by entry-point name. A module that fails to import is reported on stderr in
    one line and left out, so that one broken package does not break the command line."""
    modules = []
    eps = sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name)
    for ep in eps:
        try:
            modules.append(ep.load())
        except Exception as exc:  # a broken plug-in must not break ``flexarm --help``
            print(f"{PROG}: warning: subcommand {ep.name!r} ({ep.value}) is not available: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
    return modules


def error(message):
    """Print ``flexarm: error: message`` to stderr; return the exit status 2."""
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def main(argv=None):
    """Entry point of ``flexarm``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    from ..threads import dump_stacks_on_sigusr1, single_threaded_blas
    single_threaded_blas()
    dump_stacks_on_sigusr1()
    if argv is None:
        argv = sys.argv[1:]
    # the library's own subcommands need no other package: leave the plug-ins unloaded
    own = {name.lstrip(".") for name in SUBCOMMANDS}
    parser = build_parser(plugins=not (argv and argv[0] in own))
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        return error(str(exc))
    except SystemExit as exc:   # --help, --version
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except (CommandError,) + USER_ERRORS as exc:
        return error(_message(exc))
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:   # e.g. `flexarm invdyn ... | head`: the reader left
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


def _message(exc):
    if isinstance(exc, FileNotFoundError) and exc.filename and not exc.args[1:]:
        return f"no such file: {exc.filename}"
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.strerror or exc}: {exc.filename}"
    return str(exc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
