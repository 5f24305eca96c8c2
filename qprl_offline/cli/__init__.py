"""The ``qprl`` command: dispatches to one module per command group.

Each group module exposes ``main(argv) -> int``. User mistakes raise
:class:`~qprl_offline.errors.QPRLError`, printed here as one paragraph.
"""

from __future__ import annotations

import importlib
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
    lines = ["usage: qprl COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<8} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] in ("-V", "--version"):
        from qprl_offline.version import __version__

        print(f"qprl-offline {__version__}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"qprl: unknown command {name!r}.\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    try:
        return int(module.main(rest) or 0)
    except QPRLError as err:
        print(textwrap.fill(f"error: {err}", width=100), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
