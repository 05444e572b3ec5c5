"""`interaction-segmenter run` with the node list replaced, for the supervision tests.

python run_harness.py SUITE_JSON [run options...]
SUITE_JSON is a list of {"name", "module", "executable", "config"} (see SuiteNode); the run
options and everything else are the real command's.
"""

from __future__ import annotations

import argparse
import json
import sys

from interaction_segmenter.commands import run
from interaction_segmenter.common.errors import UserFacingError


def main(argv: list[str]) -> int:
    suite = [run.SuiteNode(**node) for node in json.loads(argv[0])]
    parser = argparse.ArgumentParser(prog="run_harness")
    run.configure(parser)
    args = parser.parse_args(argv[1:])
    try:
        return run.run(args, suite)
    except UserFacingError as error:
        print(f"run_harness: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
