"""Writing or checking a reference fixture: the shared command line of the
scripts in this folder (`generated_files` of codegen, for one JSON file).

A fixture computed through scipy's BLAS and LAPACK is not the same to the
bit on every machine: OpenBLAS picks its kernels by CPU (AVX-512, AVX2,
...), and they round differently. Such a script gives `rtol`, and
`--check` then accepts a fresh run whose numbers are within `rtol` of the
checked-in ones, relative to the largest magnitude of the array they are in;
everything else (keys, lengths, integers such as step counts, strings) must
be equal.
"""

import argparse
import json
import sys
from pathlib import Path

from ballbot_codegen import generated_files

ROOT = Path(__file__).resolve().parents[2]


def main(doc: str, name: str, build, rtol: float | None = None) -> int:
    """`build()` returns the fixture as JSON data; writes it to
    crates/ballbot-core/tests/fixtures/NAME, or with --check exits 1 if the file differs (by
    more than `rtol` in its numbers, if given)."""
    script = Path(sys.argv[0]).name
    rel = Path("crates/ballbot-core/tests/fixtures") / name

    def files():
        return [(rel, json.dumps(build(), indent=1) + "\n")]

    regenerate = f"tests/reference/{script}"
    if rtol is None or "--check" not in sys.argv[1:]:
        return generated_files.main(doc, files, root=ROOT, name=script, regenerate=regenerate)
    parser = argparse.ArgumentParser(prog=script, description=doc.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the checked-in file, write nothing")
    parser.parse_args()
    path = ROOT / rel
    old = json.loads(path.read_text()) if path.exists() else None
    differences = differ(old, build(), rtol, "")
    if differences:
        sys.stderr.write(f"{script}: OUT OF DATE  {rel} (beyond {rtol:g} of a fresh run)\n"
                         + "\n".join(differences[:generated_files.DIFF_LINES])
                         + f"\nrun {regenerate} to regenerate\n")
        return 1
    print(f"{script}: up to date   {rel} (within {rtol:g} of a fresh run)")
    return 0


def numbers(v) -> list[int | float] | None:
    """The numbers of a number or a (nested) list of numbers, flattened;
    None for anything else."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return [v]
    if isinstance(v, list):
        flat = [numbers(x) for x in v]
        if all(f is not None for f in flat):
            return [x for f in flat for x in f]
    return None


def differ(old, new, rtol: float, where: str) -> list[str]:
    """Where the checked-in `old` and the fresh `new` differ: numbers with
    a float among them by more than `rtol` of their largest magnitude,
    anything else at all."""
    at = where or "/"
    if isinstance(new, dict):
        if not isinstance(old, dict) or old.keys() != new.keys():
            return [f"{at}: the keys differ"]
        return [d for key in new for d in differ(old[key], new[key], rtol, f"{where}/{key}")]
    fresh, kept = numbers(new), numbers(old)
    if fresh is not None and kept is not None and any(isinstance(x, float) for x in fresh):
        if len(fresh) != len(kept) or json.dumps(old).count("[") != json.dumps(new).count("["):
            return [f"{at}: the shapes differ"]
        scale = max(abs(x) for x in fresh)
        return [f"{at}[{i}]: {a!r}, fresh {b!r}" for i, (a, b) in enumerate(zip(kept, fresh))
                if not abs(a - b) <= rtol * scale]
    if isinstance(new, list):
        if not isinstance(old, list) or len(old) != len(new):
            return [f"{at}: the lengths differ"]
        return [d for i, (a, b) in enumerate(zip(old, new)) for d in differ(a, b, rtol, f"{where}[{i}]")]
    if old != new or type(old) is not type(new):
        return [f"{at}: {old!r}, fresh {new!r}"]
    return []
