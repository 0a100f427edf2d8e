"""Subcommands of ``metah``; each module has ``add_parser(subparsers)`` and ``run(args)``."""
