"""``python -m pipetrack.data [NAME]``: print the path of the sample clip (or of NAME)."""

from __future__ import annotations

import sys

from pipetrack.data import SAMPLE_CLIP, data_path
from pipetrack.errors import ConfigError


def main(argv: list[str]) -> int:
    """Print the path of one shipped file; exit 2 for an unknown name."""
    if len(argv) > 1 or (argv and argv[0] in ("-h", "--help")):
        print("usage: python -m pipetrack.data [NAME]  (default: the sample clip)")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    try:
        print(data_path(argv[0] if argv else SAMPLE_CLIP))
    except ConfigError as exc:
        print(f"pipetrack.data: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
