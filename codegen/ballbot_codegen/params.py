"""The parameter tables of the three models: the one place each scalar
parameter is declared.

Each `Param` gives a model parameter's name (the Rust field, the Python
keyword, the scenario key), the derivation's symbol, its SI unit, a
one-line description, its default and the rules a value must meet. From
these tables codegen writes:

- `crates/ballbot-core/src/generated/*_params.rs`: the Rust parameter
  struct with its field docs, `Default`, `NAMES`, `UNITS`, `DOCS`,
  `DEFAULTS`, the array round trip and the per-value validation
  (`validate_scalars`; the rules that tie several values together stay in
  the model's module and are listed here as `cross_rules` for the docs);
- the Python constructors' keyword signature (real defaults, so
  `help()` and `inspect.signature` show the numbers) and docstring lists
  (marked blocks in `crates/ballbot-py/src/{ballbot,thesis,cart}.rs`);
- the constructors' stubs (marked blocks in `_ballbot.pyi`);
- the parameter section of `scenarios/README.md` (a marked block);
- the default sets of the test fixtures (`fixture.py` and friends).

Defaults are Python floats computed in the same IEEE double operations, in
the same order, as the Rust code they replace, so they are bit-identical;
the Rust and Python files carry them as shortest round-trip literals.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Check:
    """One rule of a value: `fails` is the Rust condition (on `v`) that breaks
    it, `reason` the error's text, `text` the rule in the docs."""

    fails: str
    reason: str
    text: str


POSITIVE = Check("v <= T::zero()", "must be positive", "> 0")
NOT_NEGATIVE = Check("v < T::zero()", "must not be negative", ">= 0")


def not_negative(reason: str) -> Check:
    return Check(NOT_NEGATIVE.fails, reason, NOT_NEGATIVE.text)


@dataclass(frozen=True)
class Param:
    """One scalar parameter (every value must also be finite)."""

    name: str
    symbol: str
    unit: str  # "1" when dimensionless
    doc: str  # Markdown, backticks for code
    default: float
    checks: tuple[Check, ...] = ()
    default_note: str = ""  # where a computed default comes from


@dataclass(frozen=True)
class Extra:
    """A non-scalar field of the struct (Rust only)."""

    name: str
    ty: str
    doc: str
    default: str  # Rust expression


@dataclass(frozen=True)
class Keyword:
    """A Python keyword of the constructor that is not a parameter."""

    name: str
    rust_type: str
    rust_default: str
    stub_type: str
    stub_default: str


@dataclass(frozen=True)
class Table:
    model: str  # the module: crates/ballbot-core/src/models/<model>.rs
    struct: str
    doc: str  # the struct's doc (Markdown)
    default_doc: str
    params: tuple[Param, ...]
    imports: tuple[str, ...]
    generics: str = "<T>"  # of the struct's declaration
    impl_generics: str = "<T: Real>"
    self_type: str = ""  # defaults to `struct<T>`
    extras: tuple[Extra, ...] = ()
    cross_rules: tuple[str, ...] = ()  # checked by the model's `validate`, named for the docs
    py_class: str = ""
    py_keywords: tuple[Keyword, ...] = field(default=())

    @property
    def symbols(self) -> list[str]:
        return [p.symbol for p in self.params]

    def by_symbol(self) -> dict[str, float]:
        """The defaults by the derivation's symbols, in table order."""
        return {p.symbol: p.default for p in self.params}


# --- The physical ballbot -------------------------------------------------

# The default robot (docs/model.md, "Parameters": the thesis's section 1.4
# where physical) from its primitive description: a solid-cylinder body,
# solid-disc wheels, the reflected rotor inertia `gear^2 I_rot`. Evaluated
# as `BallbotParams::with_cylinder_body` evaluates it.
_BODY_MASS, _BODY_RADIUS, _BODY_LENGTH = 10.0, 0.15, 0.5
_WHEEL_RADIUS, _WHEEL_MASS, _WHEEL_WIDTH = 0.035, 0.06, 0.03
_GEAR, _ROTOR_INERTIA = 2.7, 2.38e-5
_TILT_INERTIA = _BODY_MASS * (3.0 * _BODY_RADIUS * _BODY_RADIUS + _BODY_LENGTH * _BODY_LENGTH) / 12.0
_R2 = _WHEEL_RADIUS * _WHEEL_RADIUS
_CYLINDER = "a solid cylinder of 10 kg, radius 0.15 m, length 0.5 m"
_DISC = "a solid disc of 0.06 kg, radius 0.035 m, width 0.03 m"

BALLBOT = Table(
    model="ballbot",
    struct="BallbotParams",
    doc="""Physical parameters of the ballbot with `W` wheels, SI units.

[`Default`] gives the default robot of `docs/model.md` (the thesis's
section 1.4 where physical) on the thesis's four wheels; other wheel sets
come from [`Self::with_wheel_azimuths`]. Build a [`Ballbot`](crate::Ballbot)
with [`Ballbot::new`](crate::Ballbot::new), which validates them.
[`Self::to_array`] and [`Self::NAMES`] hold the scalar parameters (the
same for every wheel count); the wheel set is [`Self::wheel_azimuths`].""",
    default_doc="The default robot of `docs/model.md` on the thesis's four wheels.",
    imports=(
        "crate::models::ballbot::{DEFAULT_WHEELS, THESIS_AZIMUTHS_DEG}",
        "crate::models::ParamError",
    ),
    generics="<T, const W: usize = DEFAULT_WHEELS>",
    impl_generics="<T: Real, const W: usize>",
    self_type="BallbotParams<T, W>",
    params=(
        Param("ball_radius", "r_b", "m", "Ball radius `r_b`", 0.25, (POSITIVE,)),
        Param("ball_mass", "m_b", "kg", "Ball mass `m_b`", 1.5, (POSITIVE,)),
        Param("ball_inertia_factor", "k_b", "1",
              "Ball inertia factor `k_b`: `I_b = k_b m_b r_b^2` (2/3 thin shell, 2/5 solid)", 2.0 / 3.0,
              (POSITIVE,
               # A 1e-9 relative margin lets the exact limit through after rounding.
               Check("v > T::lit(2.0 / 3.0) * (T::one() + T::lit(1e-9))",
                     "must be at most 2/3 (a thin spherical shell)", "<= 2/3"))),
        Param("body_mass", "m_r", "kg", "Body mass `m_r`, the wheels and motors excluded", _BODY_MASS,
              (POSITIVE,)),
        Param("body_com_height", "l", "m", "Distance `l` from the ball centre to the body's centre of mass",
              0.75),
        Param("body_inertia_x", "I_rx", "kg m^2", "Body central inertia about its x axis `I_rx`",
              _TILT_INERTIA, (POSITIVE,), _CYLINDER),
        Param("body_inertia_y", "I_ry", "kg m^2", "Body central inertia about its y axis `I_ry`",
              _TILT_INERTIA, (POSITIVE,), _CYLINDER),
        Param("body_inertia_z", "I_rz", "kg m^2", "Body central inertia about its z axis `I_rz`",
              _BODY_MASS * _BODY_RADIUS * _BODY_RADIUS / 2.0, (POSITIVE,), _CYLINDER),
        Param("wheel_radius", "r_w", "m", "Omniwheel radius `r_w`", _WHEEL_RADIUS, (POSITIVE,)),
        Param("wheel_mass", "m_w", "kg", "Mass of one omniwheel `m_w`, at its centre", _WHEEL_MASS, (POSITIVE,)),
        Param("wheel_spin_inertia", "J_ws", "kg m^2",
              "Spin inertia of one wheel about its axle, with the reflected rotor, "
              "`J_ws = m_w r_w^2 / 2 + gear^2 I_rot`",
              _WHEEL_MASS * _R2 / 2.0 + _GEAR * _GEAR * _ROTOR_INERTIA, (POSITIVE,),
              _DISC + ", gear 2.7, rotor 2.38e-5 kg m^2"),
        Param("wheel_transverse_inertia", "J_wt", "kg m^2", "Transverse inertia of one wheel about its centre `J_wt`",
              _WHEEL_MASS * (3.0 * _R2 + _WHEEL_WIDTH * _WHEEL_WIDTH) / 12.0, (POSITIVE,), _DISC),
        Param("contact_zenith", "theta_c", "rad",
              "Contact zenith angle `theta_c` between the body's z axis and the line from the ball centre "
              "to a wheel contact",
              math.radians(38.8721),
              (Check("v <= T::zero() || v >= T::lit(core::f64::consts::FRAC_PI_2)",
                     "must lie in (0, pi/2) rad", "in (0, pi/2)"),),
              "38.8721 deg"),
        Param("gravity", "g", "m/s^2", "Gravitational acceleration `g`", 9.81, (NOT_NEGATIVE,)),
    ),
    extras=(
        Extra("wheel_azimuths", "[T; W]",
              "Azimuth `beta_i` of each wheel in the body's x-y plane, from +x toward\n+y (rad); every wheel "
              "touches the ball at [`Self::contact_zenith`].",
              "THESIS_AZIMUTHS_DEG.map(|d| T::lit(d.to_radians()))"),
    ),
    cross_rules=(
        "each body inertia at most the sum of the other two (the triangle inequality of a rigid body)",
        "the wheel set: at least 3 wheels at distinct azimuths that span the plane",
    ),
    py_class="Ballbot",
    # The wheel set (deg), one azimuth per wheel; None: the thesis's four.
    py_keywords=(
        Keyword("wheel_azimuths_deg", "Option<&Bound<'_, PyAny>>", "None", "npt.ArrayLike | None", "None"),
    ),
)

# --- The thesis's model ---------------------------------------------------

THESIS = Table(
    model="thesis",
    struct="ThesisParams",
    doc="""Parameters of the thesis model (section 1.4), SI units, one value for
all four wheels, with the thesis's symbols.

`Default` gives the thesis's values, with the motor tilt read as
2.2492 rad and `I_rot = 2.38` kg m^2 as printed (the readings of
`thesis-notes.md` that reproduce every printed coefficient).""",
    default_doc="The thesis's values (section 1.4).",
    imports=("crate::models::ParamError",),
    params=(
        Param("ball_radius", "r_ball", "m",
              "Ball radius `r_ball`. Its only role in the thesis's equations, `I_ball / r_ball^2` with "
              "`I_ball = 2/3 m_ball r_ball^2`, cancels it", 0.25, (POSITIVE,)),
        Param("body_offset", "d_torobot", "m",
              "Distance from the ball centre to the motor mounts along the body axis `d_torobot`", 0.35,
              (POSITIVE,)),
        Param("motor_offset", "d_toengine", "m", "Distance from the body axis to the back of each motor `d_toengine`",
              0.15, (POSITIVE,)),
        Param("motor_tilt", "alpha", "rad", "Motor tilt against the body's base plane `alpha`", 2.2492,
              (Check("v <= T::zero() || v >= T::lit(core::f64::consts::PI)", "must lie in (0, pi) rad",
                     "in (0, pi)"),)),
        Param("motor_length", "d_engine", "m", "Distance from the back of a motor to its wheel centre `d_engine`",
              0.08, (POSITIVE,)),
        Param("wheel_radius", "r_wheel", "m", "Omniwheel radius `r_wheel`", 0.035, (POSITIVE,)),
        Param("ball_mass", "m_ball", "kg", "Ball mass `m_ball`", 1.5, (POSITIVE,)),
        Param("body_mass", "m_robot", "kg", "Body mass `m_robot`", 10.0, (POSITIVE,)),
        Param("body_length", "l_robot", "m", "Body (solid cylinder) length `l_robot`", 0.5, (POSITIVE,)),
        Param("body_radius", "r_robot", "m", "Body (solid cylinder) radius `r_robot`", 0.15, (POSITIVE,)),
        Param("body_com_height", "d_cm", "m", "Distance from the ball centre to the body's centre of mass `d_cm`",
              0.75, (POSITIVE,)),
        Param("wheel_mass", "m_wheel", "kg", "Mass of one omniwheel `m_wheel`", 0.06, (POSITIVE,)),
        Param("wheel_width", "l_wheel", "m", "Omniwheel width `l_wheel`", 0.03, (POSITIVE,)),
        Param("gear_ratio", "gear", "1", "Gear ratio of each motor `i`", 2.7, (POSITIVE,)),
        Param("rotor_inertia", "I_rot", "kg m^2", "Rotor inertia of each motor `I_rot` (the thesis's 2.38)", 2.38,
              (NOT_NEGATIVE,)),
        Param("gravity", "g", "m/s^2", "Gravitational acceleration `g`", 9.806, (NOT_NEGATIVE,)),
    ),
    py_class="ThesisBallbot",
)

# --- The cart -------------------------------------------------------------

_FRICTION = not_negative("must not be negative (friction cannot add energy)")

CART = Table(
    model="cart",
    struct="CartParams",
    doc="Physical parameters of the cart, SI units; [`Default`] is a small cart.",
    default_doc="2 kg, 0.02 kg m^2, centre of mass 3 cm ahead of the axle, wheels of\n"
                "3.5 cm radius 10 cm either side of the centre, no friction.",
    imports=("crate::models::ParamError",),
    params=(
        Param("mass", "m", "kg", "Total mass `m`", 2.0, (POSITIVE,)),
        Param("inertia", "I", "kg m^2", "Moment of inertia about the vertical axis through the centre of mass `I`",
              0.02, (POSITIVE,)),
        Param("com_x", "c_x", "m", "Centre of mass ahead of the axle centre, along the cart's x axis, `c_x`", 0.03),
        Param("com_y", "c_y", "m", "Centre of mass left of the axle centre, along the axle, `c_y`", 0.0),
        Param("half_track", "l", "m", "Distance from the axle centre to each wheel, half the track, `l`", 0.1,
              (POSITIVE,)),
        Param("wheel_radius", "r", "m", "Wheel radius `r`", 0.035, (POSITIVE,)),
        Param("wheel_friction", "b_w", "N m s/rad",
              "Viscous friction of each wheel `b_w`: a torque `-b_w omega_i` against its rolling rate", 0.0,
              (_FRICTION,)),
        Param("yaw_friction", "b_a", "N m s/rad",
              "Viscous yaw friction `b_a`: a torque `-b_a alpha_dot` about the vertical", 0.0, (_FRICTION,)),
    ),
    cross_rules=("the centre of mass between the wheels, `|com_y| < half_track` (else the cart tips over a wheel)",),
    py_class="Cart",
    py_keywords=(Keyword("contact", "&str", '"no_slip"', 'Literal["no_slip", "free"]', '"no_slip"'),),
)

TABLES = (BALLBOT, THESIS, CART)

GENERATED_BY = "codegen (ballbot_codegen/params.py)"


# --- Rendering ------------------------------------------------------------

def literal(v: float) -> str:
    """The shortest decimal that reads back as `v`, as a Rust and Python
    float literal (with a point or an exponent)."""
    text = repr(float(v))
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"default {v!r} has no plain literal")
    return text if ("." in text or "e" in text) else text + ".0"


def short(v: float) -> str:
    return f"{v:.6g}"


def unit_text(unit: str) -> str:
    return "" if unit == "1" else unit


def _wrap(text: str, indent: str, prefix: str, width: int = 100) -> list[str]:
    """`text` as doc-comment lines (paragraphs kept; explicit newlines kept)."""
    lines = []
    for raw in text.split("\n"):
        if not raw.strip():
            lines.append(f"{indent}{prefix}".rstrip())
            continue
        line = ""
        # Words, a code span (with its spaces) kept whole.
        for word in re.findall(r"(?:``[^`]*``|`[^`]*`|[^\s`])+", raw):
            if line and len(indent) + len(prefix) + 1 + len(line) + 1 + len(word) > width:
                lines.append(f"{indent}{prefix} {line}")
                line = word
            else:
                line = f"{line} {word}" if line else word
        lines.append(f"{indent}{prefix} {line}")
    return lines


def _rule_text(p: Param) -> str:
    rules = [c.text for c in p.checks]
    return ", ".join(rules) if rules else "any finite value"


def _field_doc(p: Param) -> str:
    unit = f" ({p.unit})" if p.unit != "1" else ""
    note = f" ({p.default_note})" if p.default_note else ""
    return f"{p.doc}{unit}.\n\nDefault `{literal(p.default)}`{note}. Rule: {_rule_text(p)}."


def rust_escape(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def render_core(t: Table) -> str:
    """`crates/ballbot-core/src/generated/<model>_params.rs`."""
    self_type = t.self_type or f"{t.struct}<T>"
    n = len(t.params)
    out = [
        f"//! The parameter table of `{t.struct}`: the struct, its defaults, names,",
        "//! units, docs, the array round trip and the rules of each value.",
        "//!",
        f"//! GENERATED by `codegen/` from its parameter table (`ballbot_codegen/params.py`);",
        "//! do not edit. Regenerate with `scripts/codegen`, check with",
        "//! `scripts/codegen --check`.",
        "",
        *(f"use {i};" for i in t.imports),
        "use crate::real::Real;",
        "",
        f"use super::{t.model}::PARAM_LEN;",
        "",
        *_wrap(t.doc, "", "///"),
        "#[derive(Clone, Copy, Debug, PartialEq)]",
        f"pub struct {t.struct}{t.generics} {{",
    ]
    for p in t.params:
        out += _wrap(_field_doc(p), "    ", "///")
        out.append(f"    pub {p.name}: T,")
    for e in t.extras:
        out += _wrap(e.doc, "    ", "///")
        out.append(f"    pub {e.name}: {e.ty},")
    out += [
        "}",
        "",
        f"impl<T: Real> Default for {t.struct}<T> {{",
        *_wrap(t.default_doc, "    ", "///"),
        "    fn default() -> Self {",
        "        Self {",
        *(f"            {p.name}: T::lit({literal(p.default)})," for p in t.params),
        *(f"            {e.name}: {e.default}," for e in t.extras),
        "        }",
        "    }",
        "}",
        "",
        f"impl{t.impl_generics} {self_type} {{",
        "    /// Field names, in [`Self::to_array`] order.",
        f"    pub const NAMES: [&'static str; PARAM_LEN] = [",
        *(f'        "{p.name}",' for p in t.params),
        "    ];",
        "",
        "    /// SI unit of each value (`\"1\"`: dimensionless), in [`Self::to_array`] order.",
        f"    pub const UNITS: [&'static str; PARAM_LEN] = [",
        *(f'        "{p.unit}",' for p in t.params),
        "    ];",
        "",
        "    /// One-line description of each value, in [`Self::to_array`] order.",
        f"    pub const DOCS: [&'static str; PARAM_LEN] = [",
        *(f'        "{rust_escape(p.doc)}",' for p in t.params),
        "    ];",
        "",
        "    /// The values of [`Default`] in f64, in [`Self::to_array`] order.",
        f"    pub const DEFAULTS: [f64; PARAM_LEN] = [",
        *(f"        {literal(p.default)}," for p in t.params),
        "    ];",
        "",
        "    /// The parameters in the order the generated code reads them.",
        "    pub fn to_array(&self) -> [T; PARAM_LEN] {",
        "        [",
        *(f"            self.{p.name}," for p in t.params),
        "        ]",
        "    }",
        "",
    ]
    if t.extras:
        args = ", ".join(f"{e.name}: {e.ty}" for e in t.extras)
        out += [
            "    /// Parameters from the scalars in [`Self::to_array`] order and the",
            "    /// other fields.",
            f"    pub fn from_parts(p: &[T; PARAM_LEN], {args}) -> Self {{",
            "        Self {",
            *(f"            {p.name}: p[{i}]," for i, p in enumerate(t.params)),
            *(f"            {e.name}," for e in t.extras),
            "        }",
            "    }",
        ]
    else:
        out += [
            "    /// Parameters from an array in [`Self::to_array`] order.",
            "    pub fn from_array(p: &[T; PARAM_LEN]) -> Self {",
            "        Self {",
            *(f"            {p.name}: p[{i}]," for i, p in enumerate(t.params)),
            "        }",
            "    }",
        ]
    out += [
        "",
        "    /// Checks each value on its own: every one finite, then each field's",
        "    /// rules (in its doc) in table order. The error names the first failure.",
        "    pub(crate) fn validate_scalars(&self) -> Result<(), ParamError> {",
        "        for (name, v) in Self::NAMES.iter().zip(self.to_array()) {",
        "            if !v.is_finite() {",
        '                return Err(ParamError::new(name, v, "must be finite"));',
        "            }",
        "        }",
    ]
    for p in t.params:
        for c in p.checks:
            out += [
                f"        let v = self.{p.name};",
                f"        if {c.fails} {{",
                f'            return Err(ParamError::new("{p.name}", v, "{rust_escape(c.reason)}"));',
                "        }",
            ]
    out += ["        Ok(())", "    }", "}", ""]
    assert n == len(t.symbols)
    return "\n".join(out)


def python_doc(text: str) -> str:
    """Markdown code spans as reStructuredText literals."""
    return re.sub(r"`([^`]+)`", r"``\1``", text)


def py_doc_lines(t: Table) -> list[str]:
    """The constructor's keyword list for the class docstring."""
    lines = []
    for p in t.params:
        unit = f" {p.unit}" if p.unit != "1" else ""
        rule = f" ({_rule_text(p)})" if p.checks else ""
        lines.append(f"- ``{p.name}`` = {short(p.default)}{unit}{rule}: {python_doc(p.doc)}")
    if t.cross_rules:
        lines += ["", "Also: " + "; ".join(python_doc(r) for r in t.cross_rules) + "."]
    return lines


def py_constructor_lines(t: Table) -> list[str]:
    """The `#[new]` method: keyword-only, the defaults as literals, handing
    the keywords and the scalars in table order to the class's `build`."""
    sig = [f"{k.name} = {k.rust_default}" for k in t.py_keywords] + [
        f"{p.name} = {literal(p.default)}" for p in t.params]
    args = [f"{k.name}: {k.rust_type}" for k in t.py_keywords] + [f"{p.name}: f64" for p in t.params]
    lines = ["#[new]", "#[pyo3(signature = (", "    *,"]
    lines += [f"    {s}," for s in sig]
    lines += ["))]", "#[allow(clippy::too_many_arguments)]", "fn new("]
    lines += [f"    {a}," for a in args]
    lines += [") -> PyResult<Self> {", "    Self::build("]
    lines += [f"        {k.name}," for k in t.py_keywords]
    lines += ["        [", *(f"            {p.name}," for p in t.params), "        ],", "    )", "}"]
    return lines


def stub_lines(t: Table) -> list[str]:
    lines = ["def __new__(", "    cls,", "    *,"]
    lines += [f"    {k.name}: {k.stub_type} = {k.stub_default}," for k in t.py_keywords]
    lines += [f"    {p.name}: float = {literal(p.default)}," for p in t.params]
    lines += [f") -> {t.py_class}: ..."]
    return lines


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def readme_lines() -> list[str]:
    """The parameter section of scenarios/README.md."""
    kinds = {"ballbot": "`kind = \"ballbot\"`", "thesis": "`kind = \"thesis\"`", "cart": "`kind = \"cart\"`"}
    lines = []
    for t in TABLES:
        lines += [f"#### {kinds[t.model]}", "",
                  "| key | unit | default | rule | meaning |",
                  "|---|---|---|---|---|"]
        for p in t.params:
            note = f" ({p.default_note})" if p.default_note else ""
            lines.append(f"| `{p.name}` | {unit_text(p.unit)} | {literal(p.default)}{note} | {_rule_text(p)} "
                         f"| {_md(p.doc)} |")
        if t.cross_rules:
            lines += ["", "Also: " + "; ".join(t.cross_rules) + "."]
        lines.append("")
    return lines[:-1]


# --- Marked blocks in hand-written files ----------------------------------

def splice(text: str, tag: str, body: list[str], path: str = "") -> str:
    """`text` with the lines between the markers `BEGIN generated {tag}` and
    `END generated {tag}` replaced by `body`, indented like the BEGIN line."""
    lines = text.split("\n")
    begin = [i for i, s in enumerate(lines) if f"BEGIN generated {tag}" in s]
    end = [i for i, s in enumerate(lines) if f"END generated {tag}" in s]
    if len(begin) != 1 or len(end) != 1 or end[0] < begin[0]:
        raise ValueError(f"{path}: needs one `BEGIN generated {tag}` line and one `END generated {tag}` "
                         f"line after it (found {len(begin)} and {len(end)})")
    indent = lines[begin[0]][: len(lines[begin[0]]) - len(lines[begin[0]].lstrip())]
    new = [f"{indent}{s}".rstrip() for s in body]
    return "\n".join(lines[: begin[0] + 1] + new + lines[end[0]:])


def py_source(t: Table, text: str, path: str) -> str:
    text = splice(text, "parameter list", [f"/// {s}".rstrip() for s in _py_doc_wrapped(t)], path)
    return splice(text, "constructor", py_constructor_lines(t), path)


def _py_doc_wrapped(t: Table) -> list[str]:
    out = []
    for item in py_doc_lines(t):
        wrapped = _wrap(item, "", "", 96)
        out.append(wrapped[0].strip())
        hang = "  " if item.startswith("- ") else ""
        out += [hang + w.strip() for w in wrapped[1:]]
    return out


def stubs(text: str, path: str) -> str:
    for t in TABLES:
        text = splice(text, f"{t.py_class} constructor", stub_lines(t), path)
    return text


def readme(text: str, path: str) -> str:
    return splice(text, "parameters", readme_lines(), path)
