"""Subcommands of the `movingmass` CLI: each module has ``add_parser(subparsers)`` and ``run(args)``."""
