"""The parameter tables and what is made from them."""

import math
import re

import pytest

from ballbot_codegen import __main__ as cli
from ballbot_codegen import params
from ballbot_codegen.models import ballbot, cart, thesis


def test_the_derivations_read_the_tables_order():
    for table, model in ((params.BALLBOT, ballbot), (params.THESIS, thesis), (params.CART, cart)):
        assert [str(s) for s in model.PARAMS] == table.symbols
        names = [p.name for p in table.params]
        assert len(set(names)) == len(names) and len(set(table.symbols)) == len(names)


def test_literals_read_back_to_the_same_double():
    for table in params.TABLES:
        for p in table.params:
            text = params.literal(p.default)
            assert float(text) == p.default and re.fullmatch(r"\d+(\.\d+)?(e-?\d+)?", text), text
            assert "." in text or "e" in text  # a float literal in Rust
    with pytest.raises(ValueError):
        params.literal(-1.0)  # pyo3 shows a negative default as `...`
    with pytest.raises(ValueError):
        params.literal(math.inf)


def test_defaults_are_computed_as_the_rust_code_computed_them():
    d = {p.name: p.default for p in params.BALLBOT.params}
    # `BallbotParams::with_cylinder_body`, operation by operation.
    m, r, length = 10.0, 0.15, 0.5
    assert d["body_inertia_x"] == m * (3.0 * r * r + length * length) / 12.0 == d["body_inertia_y"]
    assert d["body_inertia_z"] == m * r * r / 2.0
    assert d["contact_zenith"] == 38.8721 * (math.pi / 180.0)
    assert d["wheel_spin_inertia"] == 0.06 * (0.035 * 0.035) / 2.0 + 2.7 * 2.7 * 2.38e-5


def test_rust_struct_has_every_field_default_and_rule():
    text = params.render_core(params.CART)
    for p in params.CART.params:
        assert f"    pub {p.name}: T," in text
        assert f"            {p.name}: T::lit({params.literal(p.default)})," in text
    assert text.count('"must be positive"') == 4
    assert text.count('"must not be negative (friction cannot add energy)"') == 2


def test_python_constructor_and_stub_carry_the_real_defaults():
    lines = params.py_constructor_lines(params.CART)
    assert '    contact = "no_slip",' in lines and "    inertia = 0.02," in lines and "    mass: f64," in lines
    stub = params.stub_lines(params.BALLBOT)
    assert "    wheel_transverse_inertia: float = 2.2875e-05," in stub
    assert stub[-1] == ") -> Ballbot: ..."
    # The docstring turns Markdown code spans into reST literals and wraps
    # without splitting one.
    doc = params._py_doc_wrapped(params.CART)
    assert not any(line.count("``") % 2 for line in doc), doc


def test_splice_replaces_only_the_marked_block_and_needs_its_markers():
    text = "keep\n  # BEGIN generated x (codegen)\n  stale\n  # END generated x\nkeep too"
    assert params.splice(text, "x", ["a", "", "b"]) == (
        "keep\n  # BEGIN generated x (codegen)\n  a\n\n  b\n  # END generated x\nkeep too")
    for broken in ("no markers", "# END generated x\n# BEGIN generated x",
                   "# BEGIN generated x\n# BEGIN generated x\n# END generated x"):
        with pytest.raises(ValueError, match="generated x"):
            params.splice(broken, "x", [], "f.rs")


def test_check_sees_an_edited_block():
    # A hand edit inside a generated block (here the README's table) makes
    # the freshly rendered file differ from the file: `--check` fails.
    readme = cli.ROOT / "scenarios/README.md"
    text = readme.read_text()
    assert params.readme(text, "README.md") == text, "scenarios/README.md is stale: run scripts/codegen"
    edited = text.replace("| `body_mass` | kg | 10.0 |", "| `body_mass` | kg | 11.0 |")
    assert edited != text and params.readme(edited, "README.md") == text


def test_parameter_outputs_are_current():
    for rel, fresh in cli.parameter_outputs().items():
        assert (cli.ROOT / rel).read_text() == fresh, f"{rel} is stale: run scripts/codegen"


def test_every_output_of_the_tables_is_checked():
    made = {str(p) for p in cli.parameter_outputs()}
    for t in params.TABLES:
        assert f"crates/ballbot-core/src/generated/{t.model}_params.rs" in made
        assert f"crates/ballbot-py/src/{t.model}.rs" in made
    assert {"crates/ballbot-py/python/ballbot/_ballbot.pyi", "scenarios/README.md"} <= made
