"""Prints the ```bash block of README.md whose first line is ``# ci: TAG`` (for .ci/run).

Usage: python scripts/readme_block.py TAG  — exits 1 when no block carries the tag, so the
README and CI cannot drift apart silently.
"""

from __future__ import annotations

import pathlib
import re
import sys

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def block(tag: str) -> str:
    for body in re.findall(r"```bash\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S):
        if body.splitlines()[0].strip() == f"# ci: {tag}":
            return body
    raise SystemExit(f"README.md has no ```bash block starting with '# ci: {tag}'")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    sys.stdout.write(block(sys.argv[1]))
