"""Command line: regenerate the Rust models and test fixtures, or check them.

    python -m ballbot_codegen           write every generated file
    python -m ballbot_codegen --check   exit 1 if a checked-in file differs
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

from . import cart_fixture, emit_ballbot, emit_cart, emit_thesis, fixture, params, thesis_fixture

ROOT = Path(__file__).resolve().parents[2]


def _spliced(rel: str, render) -> tuple[Path, str]:
    """A hand-written file with its generated blocks rendered afresh."""
    return Path(rel), render((ROOT / rel).read_text(), rel)


def parameter_outputs() -> dict[Path, str]:
    """The files made from the parameter tables (`params.py`)."""
    out = {}
    for t in params.TABLES:
        out[Path(f"crates/ballbot-core/src/generated/{t.model}_params.rs")] = params.render_core(t)
        rel, text = _spliced(f"crates/ballbot-py/src/{t.model}.rs", lambda s, r, t=t: params.py_source(t, s, r))
        out[rel] = text
    for rel, render in (("crates/ballbot-py/python/ballbot/_ballbot.pyi", params.stubs),
                        ("scenarios/README.md", params.readme)):
        path, text = _spliced(rel, render)
        out[path] = text
    return out


def outputs() -> dict[Path, str]:
    """Every generated file, by path relative to the repository root."""
    return {
        **parameter_outputs(),
        Path("crates/ballbot-core/src/generated/ballbot.rs"): emit_ballbot.render(),
        Path("tests/fixtures/ballbot_dynamics.json"): fixture.ballbot_fixture(),
        Path("tests/fixtures/ballbot_wheels_dynamics.json"): fixture.wheels_fixture(),
        Path("crates/ballbot-core/src/generated/cart.rs"): emit_cart.render(),
        Path("tests/fixtures/cart_dynamics.json"): cart_fixture.cart_fixture(),
        Path("crates/ballbot-core/src/generated/thesis.rs"): emit_thesis.render(),
        Path("tests/fixtures/thesis_dynamics.json"): thesis_fixture.thesis_fixture(),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="ballbot_codegen", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the checked-in files, write nothing")
    args = parser.parse_args(argv)
    stale = []
    for rel, text in outputs().items():
        path = ROOT / rel
        old = path.read_text() if path.exists() else ""
        if old == text:
            continue
        if args.check:
            stale.append(rel)
            diff = difflib.unified_diff(old.splitlines(), text.splitlines(), str(rel), "fresh", lineterm="", n=1)
            sys.stderr.write("\n".join(list(diff)[:40]) + "\n")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"wrote {rel}")
    if stale:
        sys.stderr.write(f"codegen --check: {len(stale)} generated file(s) out of date: "
                         + ", ".join(map(str, stale)) + "\nrun scripts/codegen to regenerate\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
