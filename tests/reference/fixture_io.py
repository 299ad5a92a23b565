"""Writing or checking a reference fixture: the shared command line of the
scripts in this folder (`generated_files` of codegen, for one JSON file)."""

import json
import sys
from pathlib import Path

from ballbot_codegen import generated_files

ROOT = Path(__file__).resolve().parents[2]


def main(doc: str, name: str, build) -> int:
    """`build()` returns the fixture as JSON data; writes it to
    tests/fixtures/NAME, or with --check exits 1 if the file differs."""
    script = Path(sys.argv[0]).name
    return generated_files.main(doc, lambda: [(Path("tests/fixtures") / name, json.dumps(build(), indent=1) + "\n")],
                                root=ROOT, name=script, regenerate=f"tests/reference/{script}")
