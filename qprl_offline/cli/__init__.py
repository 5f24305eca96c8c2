"""The ``qprl`` command: dispatches to one module per command group.

Each group module exposes ``main(argv) -> int``. User mistakes raise
:class:`~qprl_offline.errors.QPRLError`, printed here as one paragraph, also when a library
(Lightning, jsonargparse, Minari) wrapped it in an exception of its own. Anything else is
printed as one paragraph too; ``qprl --debug COMMAND ...`` (or ``QPRL_DEBUG=1``) shows the
traceback instead.
"""

from __future__ import annotations

import importlib
import os
import sys
import textwrap

from qprl_offline.errors import QPRLError

COMMANDS: dict[str, tuple[str, str]] = {
    "dataset": ("qprl_offline.cli.dataset", "build, inspect, import, export and relabel datasets"),
    "fit": ("qprl_offline.cli.fit", "train a learner from a YAML config (LightningCLI)"),
    "eval": ("qprl_offline.cli.evaluate", "evaluate a checkpoint online in MuJoCo"),
    "demo": ("qprl_offline.cli.demo", "build, train, evaluate and report on PointMaze-UMaze"),
    "bench": ("qprl_offline.cli.bench", "run a benchmark suite and write the paper-style tables"),
}


def _usage() -> str:
    lines = ["usage: qprl [--debug] COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<8} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "--debug (or QPRL_DEBUG=1): show tracebacks instead of one-paragraph errors"]
    return "\n".join(lines)


def user_error(err: BaseException) -> QPRLError | None:
    """The QPRLError behind ``err``, following the chain of causes and contexts."""
    seen: set[int] = set()
    stack: list[BaseException | None] = [err]
    while stack:
        e = stack.pop()
        if e is None or id(e) in seen:
            continue
        seen.add(id(e))
        if isinstance(e, QPRLError):
            return e
        stack += [e.__cause__, e.__context__]
    return None


def _paragraph(text: str) -> str:
    return textwrap.fill(" ".join(text.split()), width=100)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] in ("-V", "--version"):
        from qprl_offline.version import __version__

        print(f"qprl-offline {__version__}")
        return 0
    debug = os.environ.get("QPRL_DEBUG", "") not in ("", "0")
    if argv[0] == "--debug":
        debug, argv = True, argv[1:]
        if not argv:
            print(_usage())
            return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"qprl: unknown command {name!r}.\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    try:
        return int(module.main(rest) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # noqa: BLE001 - every failure ends in one paragraph
        if debug:
            raise
        found = user_error(err)
        if found is not None:
            print(_paragraph(f"error: {found}"), file=sys.stderr)
            return 2
        print(_paragraph(f"error: qprl {name} failed with {type(err).__name__}: {err}. This is "
                         "not a mistake the library recognises; re-run with `qprl --debug "
                         f"{name} ...` for the traceback, and report it if it looks like a "
                         "bug."), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
