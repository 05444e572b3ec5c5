"""`make demo`: the main job on the shipped data.

Until the live nodes and the offline analyser exist (issue: live interaction nodes),
this runs what exists and says so.
"""

from __future__ import annotations

import sys

from interaction_segmenter.cli import main as cli_main


def main() -> int:
    print("make demo: the end-to-end job (replay through the live nodes) is not built yet;")
    print("running `interaction-segmenter info` to show the install works.")
    return cli_main(["info"])


if __name__ == "__main__":
    sys.exit(main())
