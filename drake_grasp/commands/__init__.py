"""The CLI's subcommands, one module each.

A subcommand module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``, and is listed in :data:`COMMANDS` (in the order ``--help`` shows).
"""

COMMANDS = ("demo", "objects", "reach", "enclose", "synthesize", "criteria_study", "map_grasp", "train_stability", "experiment", "pipeline")
