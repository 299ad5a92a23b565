"""Writing or checking a reference fixture: the shared command line of the
scripts in this folder."""

import argparse
import json
import sys
from pathlib import Path

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


def main(doc: str, name: str, build) -> int:
    """`build()` returns the fixture as JSON data; writes it to
    tests/fixtures/NAME, or with --check exits 1 if the file differs."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args()
    path = FIXTURES / name
    fresh = build()
    if args.check:
        if not path.exists() or json.loads(path.read_text()) != fresh:
            print(f"{path} is stale; rerun {Path(sys.argv[0]).name} without --check", file=sys.stderr)
            return 1
        print(f"{path} is up to date")
        return 0
    path.write_text(json.dumps(fresh, indent=1) + "\n")
    print(f"wrote {path}")
    return 0
