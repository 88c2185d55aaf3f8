"""One module per ``dmptamp`` subcommand: ``add_arguments(parser)`` and ``run(args) -> int``.

Commands own the terminal (progress, tables); the library below them only logs.
"""

import argparse
from pathlib import Path


def add_config_arguments(parser: argparse.ArgumentParser, config_name: str, example: str) -> None:
    """Add ``--config FILE`` and repeatable ``--set KEY=VALUE`` for the config ``config_name``.

    The parsed values land in ``args.config`` and ``args.overrides`` (for
    :func:`dmptamp.config.load_config`).
    """
    parser.add_argument("--config", type=Path, default=None, help=f"TOML file of {config_name}")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a config value, e.g. {example}",
    )
