"""Generated files: write them, or (`--check`) compare them with the
checked-in copies and fail on a difference.

The one command line of every generator in the repository: codegen
(`python -m ballbot_codegen`), `scripts/thesis-report` and the reference
fixtures in `tests/reference/`.
"""

from __future__ import annotations

import argparse
import difflib
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

#: Lines of unified diff shown per stale file.
DIFF_LINES = 40


def sync(files: Iterable[tuple[Path, str]], *, root: Path, check: bool, name: str, regenerate: str) -> int:
    """Writes each `(path relative to root, text)` whose file differs, or
    with `check` writes nothing and reports the stale files with a diff.

    `files` may be lazy: each file is reported (stdout, flushed) as soon as
    it is made, so a slow generator shows its progress. `name` prefixes the
    messages, `regenerate` is the command named in the failure message.
    Returns the exit status: 1 if `check` found a difference, else 0.
    """
    stale, count = [], 0
    for rel, text in files:
        count += 1
        path = root / rel
        old = path.read_text() if path.exists() else None
        if old == text:
            print(f"{name}: up to date   {rel}", flush=True)
        elif check:
            stale.append(rel)
            print(f"{name}: OUT OF DATE  {rel}", flush=True)
            diff = difflib.unified_diff((old or "").splitlines(), text.splitlines(), str(rel), "fresh",
                                        lineterm="", n=1)
            sys.stderr.write("\n".join(list(diff)[:DIFF_LINES]) + "\n")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"{name}: wrote        {rel}", flush=True)
    if stale:
        sys.stderr.write(f"{name} --check: {len(stale)} of {count} generated file(s) out of date: "
                         + ", ".join(map(str, stale)) + f"\nrun {regenerate} to regenerate\n")
        return 1
    print(f"{name}: {count} file(s) {'checked' if check else 'current'}", flush=True)
    return 0


def main(doc: str, files: Callable[[], Iterable[tuple[Path, str]]], *, root: Path, name: str,
         regenerate: str, argv: list[str] | None = None) -> int:
    """The shared command line: `[--check]`, then `sync(files(), ...)`.
    `doc`'s first line is the description shown by `--help`."""
    parser = argparse.ArgumentParser(prog=name, description=doc.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the checked-in files, write nothing")
    args = parser.parse_args(argv)
    return sync(files(), root=root, check=args.check, name=name, regenerate=regenerate)
