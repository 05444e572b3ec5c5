"""The `interaction-segmenter` subcommands: argparse and wiring only, one module each.

Each module provides ``configure(parser)`` and ``run(args) -> int`` and is registered in
`interaction_segmenter.cli`. Nothing else in the package imports this room.
"""

__all__: list[str] = []
