"""Batch stepping in every vector instruction set this CPU has, each forced
by ``BALLBOT_SIMD`` in a fresh interpreter (the variable is read at
import): bit-identical to stepping alone on three and four wheels, batch
sizes that leave a partial last vector, one thread and several; and a set
the CPU lacks or an unknown name failing the import with a clear message."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import ballbot

TESTS = Path(__file__).resolve().parent
DETECTED = ballbot.simd()["detected"]
#: Every instruction-set name, on any architecture.
KNOWN = ("sse2", "avx2", "avx512f", "neon", "portable")
LANES = {"sse2": 2, "avx2": 4, "avx512f": 8, "neon": 2, "portable": 4}


def python(simd: str | bytes | None, *argv: str) -> subprocess.CompletedProcess[str]:
    """Runs ``python *argv`` in a fresh interpreter with ``BALLBOT_SIMD``
    set to ``simd`` (unset for ``None``)."""
    env = {k: v for k, v in os.environb.items() if k != b"BALLBOT_SIMD"}
    if simd is not None:
        env[b"BALLBOT_SIMD"] = simd.encode() if isinstance(simd, str) else simd
    return subprocess.run([sys.executable, *argv], env=env, capture_output=True, text=True, timeout=600, cwd=TESTS)


def test_simd_describes_the_set_in_use() -> None:
    info = ballbot.simd()
    assert set(info) == {"lanes", "isa", "detected"}
    assert info["detected"] and set(info["detected"]) <= set(KNOWN)
    assert info["isa"] in info["detected"]
    assert info["lanes"] == LANES[info["isa"]]
    widths = [LANES[name] for name in info["detected"]]
    assert widths == sorted(widths)


@pytest.mark.parametrize("simd", [None, ""])
def test_unset_or_empty_is_the_widest(simd: str | None) -> None:
    done = python(simd, "-c", "import ballbot; print(ballbot.simd()['isa'])")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == DETECTED[-1]


BIT_FOR_BIT = textwrap.dedent(
    """
    import sys
    import numpy as np
    import ballbot

    isa = sys.argv[1]
    info = ballbot.simd()
    assert info["isa"] == isa, info
    lanes = info["lanes"]
    rng = np.random.default_rng(7)
    scale = np.array([1.0, 1.0, 0.3, 0.3, 3.0, 0.5, 0.5, 1.0, 1.0, 2.0])
    robots = {
        "4 wheels": ballbot.Ballbot(body_mass=9.0),
        "3 wheels": ballbot.Ballbot(wheel_azimuths_deg=[90.0, 210.0, 330.0]),
        "3 irregular wheels": ballbot.Ballbot(wheel_azimuths_deg=[0.0, 100.0, 230.0]),
    }
    # One partial vector, whole ones and a rest, and enough work for threads.
    for rows, steps in [(1, 3), (lanes - 1, 3), (lanes + 1, 3), (3 * lanes + 3, 2), (2051, 2)]:
        for name, robot in robots.items():
            x = rng.uniform(-1, 1, (rows, 10)) * scale
            tau = rng.uniform(-1, 1, (rows, robot.INPUT_SIZE))
            alone = x.copy()
            for i in range(rows):
                for _ in range(steps):
                    alone[i] = robot.step(alone[i], tau[i], 1e-3)
            got = robot.step_batch(x, tau, 1e-3, steps=steps)
            differ = got.view(np.uint64) != alone.view(np.uint64)
            assert not differ.any(), f"{isa}, {name}, {rows} rows: {np.argwhere(differ)[:3]}"
    print("ok")
    """
)


@pytest.mark.parametrize("isa", DETECTED)
def test_every_set_steps_bit_for_bit(isa: str) -> None:
    done = python(isa, "-c", BIT_FOR_BIT, isa)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


@pytest.mark.parametrize("isa", DETECTED)
def test_batch_tests_pass_in_every_set(isa: str) -> None:
    """The batch and batch property tests, run again in each forced set."""
    done = python(
        isa,
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "test_batch.py",
        "test_hypothesis.py::test_batch_equals_single_bitwise",
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_avx512_names_avx512f() -> None:
    """``avx512`` is another name for ``avx512f``: the same set where the CPU
    has it, and the same failed import where it does not."""
    show = ("-c", "import ballbot; print(ballbot.simd()['isa'])")
    alias, full = python("avx512", *show), python("avx512f", *show)
    if "avx512f" in DETECTED:
        assert (alias.returncode, alias.stdout.strip()) == (0, "avx512f"), alias.stderr
    else:
        assert alias.returncode == full.returncode == 1, (alias.stderr, full.stderr)
        last = [done.stderr.strip().splitlines()[-1] for done in (alias, full)]
        assert last[0].replace("BALLBOT_SIMD=avx512:", "BALLBOT_SIMD=avx512f:") == last[1]


def import_error(simd: str | bytes) -> str:
    """The last line of the traceback of ``import ballbot`` under ``simd``."""
    done = python(simd, "-c", "import ballbot")
    assert done.returncode == 1, (done.returncode, done.stderr)
    return done.stderr.strip().splitlines()[-1]


def test_a_set_the_cpu_lacks_fails_the_import() -> None:
    missing = next(name for name in KNOWN if name not in DETECTED)
    have = ", ".join(DETECTED)
    assert import_error(missing) == f"ImportError: BALLBOT_SIMD={missing}: this CPU has no {missing} (it has {have})"


@pytest.mark.parametrize("simd", ["avx3", "AVX2", " sse2", "avx512f,avx2"])
def test_an_unknown_name_fails_the_import(simd: str) -> None:
    expected = f"unknown instruction set {simd!r}".replace("'", '"')
    assert import_error(simd).startswith(f"ImportError: BALLBOT_SIMD={simd}: {expected}: expected one of ")


def test_a_name_that_is_not_utf8_fails_the_import() -> None:
    assert import_error(b"avx\xff").startswith("ImportError: BALLBOT_SIMD is not valid UTF-8")
