"""Command line: regenerate the Rust models and test fixtures, or check them.

    python -m ballbot_codegen           write every generated file
    python -m ballbot_codegen --check   exit 1 if a checked-in file differs
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

from . import cart_fixture, emit_ballbot, emit_cart, emit_thesis, fixture, generated_files, params, thesis_fixture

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


def outputs() -> Iterator[tuple[Path, str]]:
    """Every generated file, by path relative to the repository root, each
    made when asked for (the derivations take a while)."""
    yield from parameter_outputs().items()
    yield Path("crates/ballbot-core/src/generated/ballbot.rs"), emit_ballbot.render()
    yield Path("crates/ballbot-core/tests/fixtures/ballbot_dynamics.json"), fixture.ballbot_fixture()
    yield Path("crates/ballbot-core/tests/fixtures/ballbot_wheels_dynamics.json"), fixture.wheels_fixture()
    yield Path("crates/ballbot-core/src/generated/cart.rs"), emit_cart.render()
    yield Path("crates/ballbot-core/tests/fixtures/cart_dynamics.json"), cart_fixture.cart_fixture()
    yield Path("crates/ballbot-core/src/generated/thesis.rs"), emit_thesis.render()
    yield Path("crates/ballbot-core/tests/fixtures/thesis_dynamics.json"), thesis_fixture.thesis_fixture()


def main(argv=None) -> int:
    return generated_files.main(__doc__, outputs, root=ROOT, name="codegen", regenerate="scripts/codegen", argv=argv)


if __name__ == "__main__":
    sys.exit(main())
