"""One module per ``dmptamp`` subcommand: ``add_arguments(parser)`` and ``run(args) -> int``.

Commands own the terminal (progress, tables); the library below them only logs.
"""
