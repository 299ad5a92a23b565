"""Property tests of the Python boundary (hypothesis, fixed seed, bounded
budget: see the profiles in conftest.py).

Any array -- any shape, dtype (big-endian, object, strings, dates), layout
(C, Fortran, strided views, read-only, 0-d, empty) and values (NaN, inf,
huge, tiny) -- passed to any public entry point gives a result or one of
the documented exceptions; never a PanicException, a SystemError or a
crash. And batch stepping equals stepping alone, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import ballbot
import ballbot.envs
from conftest import assert_bits_equal

#: What bad input may raise.
DOCUMENTED = (ValueError, TypeError, ballbot.IntegrationError, MemoryError)

MODELS = {
    "Ballbot": ballbot.Ballbot(),
    "ThesisBallbot": ballbot.ThesisBallbot(),
    "Cart": ballbot.Cart(),
    # Every shipped robot, and irregular wheel sets of three and five wheels.
    **{f"robot {r['name']}": ballbot.Ballbot.from_robot(r["name"]) for r in ballbot.robots()},
    "Ballbot, 3 irregular wheels": ballbot.Ballbot(wheel_azimuths_deg=[0.0, 100.0, 230.0]),
    "Ballbot, 5 irregular wheels": ballbot.Ballbot(wheel_azimuths_deg=[10.0, 80.0, 170.0, 200.0, 300.0]),
}
ROBOT_NAMES = [r["name"] for r in ballbot.robots()]

#: Any float: NaN, infinities, huge, tiny and subnormal ones included.
any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
#: Mostly ordinary positive values, sometimes anything.
some_float = st.one_of(st.floats(1e-3, 10.0), any_float)

real_dtypes = st.one_of(
    hnp.floating_dtypes(endianness="?"),
    hnp.integer_dtypes(endianness="?"),
    hnp.unsigned_integer_dtypes(endianness="?"),
    hnp.boolean_dtypes(),
)
other_dtypes = st.one_of(
    hnp.complex_number_dtypes(endianness="?"),
    hnp.unicode_string_dtypes(max_len=3),
    hnp.byte_string_dtypes(max_len=3),
    hnp.datetime64_dtypes(),
    hnp.timedelta64_dtypes(),
)


def shapes(*good: tuple[int, ...]) -> st.SearchStrategy[tuple[int, ...]]:
    """The shapes an argument wants, often; any small shape (0-d, empty) too."""
    return st.one_of(*(st.just(s) for s in good), hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5))


def layout(a: np.ndarray, how: str) -> Any:
    """`a` in another memory layout, or as another kind of Python object."""
    if how == "fortran":
        return np.asfortranarray(a)
    if how == "strided" and a.ndim >= 1:
        wide = np.zeros((*a.shape[:-1], 2 * a.shape[-1]), dtype=a.dtype)
        wide[..., ::2] = a
        return wide[..., ::2]
    if how == "reversed" and a.ndim >= 1:
        return a[::-1].copy()[::-1]
    if how == "read_only":
        a = a.copy()
        a.flags.writeable = False
        return a
    if how == "list":
        return a.tolist()
    return a


layouts = st.sampled_from(["c", "fortran", "strided", "reversed", "read_only", "list"])


@st.composite
def hostile(draw: st.DrawFn, *good: tuple[int, ...]) -> Any:
    """An array-like aimed at an argument that wants one of the shapes `good`."""
    shape = draw(shapes(*good))
    kind = draw(st.sampled_from(["float64", "real", "other", "object", "scalar"]))
    if kind == "float64":
        a = draw(hnp.arrays(np.float64, shape, elements=any_float))
    elif kind == "real":
        a = draw(hnp.arrays(draw(real_dtypes), shape))
    elif kind == "other":
        a = draw(hnp.arrays(draw(other_dtypes), shape))
    elif kind == "object":
        items = st.one_of(any_float, st.none(), st.text(max_size=2), st.integers(-(2**70), 2**70))
        a = np.empty(shape, dtype=object)
        for index in np.ndindex(*shape):
            a[index] = draw(items)
    else:
        return draw(st.one_of(any_float, st.none(), st.text(max_size=3), st.integers(-5, 5)))
    return layout(a, draw(layouts))


def documented(call: Callable[[], Any]) -> Any:
    """Runs `call`; a result or a documented exception is fine."""
    try:
        return call()
    except DOCUMENTED:
        return None


model_names = st.sampled_from(sorted(MODELS))


@given(model_names, st.data())
def test_derivative_linearize_tilt(name: str, data: st.DataObject) -> None:
    model = MODELS[name]
    n, m = model.STATE_SIZE, model.INPUT_SIZE
    x = data.draw(hostile((n,)))
    tau = data.draw(hostile((m,)))
    documented(lambda: model.derivative(x, tau))
    documented(lambda: model.linearize(x, tau))
    documented(lambda: model.linearize(x))
    documented(lambda: model.tilt(data.draw(hostile((n,), (3, n), (0, n)))))
    documented(lambda: model.energy(x))
    documented(lambda: model.wheel_speeds(x))
    if isinstance(model, ballbot.Cart):
        documented(lambda: model.affine(x))


@given(model_names, st.data(), any_float, st.sampled_from(["rk4", "rk45", "euler"]), some_float, some_float)
def test_step(name: str, data: st.DataObject, dt: float, method: str, rtol: float, atol: float) -> None:
    model = MODELS[name]
    x = data.draw(hostile((model.STATE_SIZE,)))
    tau = data.draw(hostile((model.INPUT_SIZE,)))
    documented(lambda: model.step(x, tau, dt, method, rtol=rtol, atol=atol))  # type: ignore[arg-type]


@given(model_names, st.data(), st.one_of(st.just(1e-3), any_float), st.integers(-1, 3))
def test_step_batch(name: str, data: st.DataObject, dt: float, steps: int) -> None:
    model = MODELS[name]
    n, m = model.STATE_SIZE, model.INPUT_SIZE
    rows = data.draw(st.integers(0, 9))
    x = data.draw(hostile((rows, n)))
    tau = data.draw(hostile((rows, m)))
    documented(lambda: model.step_batch(x, tau, dt, steps=steps))
    out = data.draw(st.one_of(st.just("x"), hostile((rows, n))))
    documented(lambda: model.step_batch(x, tau, dt, steps=steps, out=x if out == "x" else out))


controllers = st.sampled_from(["none", "lqr", "pid", "callable", "junk", "feedback_wrong_size"])


def controller(kind: str, model: Any, data: st.DataObject) -> Any:
    if kind == "lqr":
        # A Ballbot at its trim: the origin is no equilibrium of an irregular one.
        at = {"at": "trim"} if isinstance(model, ballbot.Ballbot) else {}
        K, _ = ballbot.lqr(*model.linearize(**at), np.eye(model.STATE_SIZE), np.eye(model.INPUT_SIZE))
        return ballbot.StateFeedback(K)
    if kind == "pid":
        return ballbot.BallbotPid.pole_placement(MODELS["Ballbot"], 20.0, 5.0)
    if kind == "callable":
        reply = data.draw(hostile((model.INPUT_SIZE,)))
        return lambda t, x: reply
    if kind == "junk":
        return data.draw(hostile((1,)))
    if kind == "feedback_wrong_size":
        return ballbot.StateFeedback(np.zeros((1, 2)))
    return None


@given(model_names, st.data(), controllers, st.sampled_from(["rk4", "rk45", "?"]))
def test_simulate(name: str, data: st.DataObject, kind: str, method: str) -> None:
    model = MODELS[name]
    x0 = data.draw(hostile((model.STATE_SIZE,)))
    t_final = data.draw(st.one_of(st.sampled_from([0.0, 0.01, 0.05]), any_float))
    control_rate = data.draw(st.one_of(st.sampled_from([100.0, 1000.0]), any_float))
    dt = data.draw(st.one_of(st.none(), st.sampled_from([1e-3, 1e-4]), any_float))
    # A valid run stays short: at most 100 samples of at most 100 steps.
    if math.isfinite(t_final) and math.isfinite(control_rate) and t_final > 0 and control_rate > 0:
        assume(t_final * control_rate <= 100)
        if dt is not None and math.isfinite(dt) and dt > 0:
            # Not 1 / (control_rate * dt): the product of two tiny numbers
            # underflows to 0.
            assume(control_rate * dt * 100 >= 1)
    torque_limit = data.draw(st.one_of(st.none(), any_float, hostile((model.INPUT_SIZE,))))
    max_tilt = data.draw(st.one_of(st.none(), any_float))
    rtol = data.draw(st.one_of(st.just(1e-6), any_float))
    atol = data.draw(st.one_of(st.just(1e-9), any_float))
    ctrl = controller(kind, model, data)
    documented(
        lambda: model.simulate(
            x0,
            t_final,
            ctrl,
            dt=dt,
            control_rate=control_rate,
            torque_limit=torque_limit,
            method=method,  # type: ignore[arg-type]
            max_tilt=max_tilt,
            rtol=rtol,
            atol=atol,
        )
    )


@given(st.data(), st.integers(1, 13), st.integers(1, 5), st.booleans())
def test_lqr_and_dlqr(data: st.DataObject, n: int, m: int, cross: bool) -> None:
    a = data.draw(hostile((n, n)))
    b = data.draw(hostile((n, m)))
    q = data.draw(st.one_of(st.just(np.eye(n)), hostile((n, n))))
    r = data.draw(st.one_of(st.just(np.eye(m)), hostile((m, m))))
    nn = data.draw(hostile((n, m))) if cross else None
    documented(lambda: ballbot.lqr(a, b, q, r, nn))
    documented(lambda: ballbot.dlqr(a, b, q, r, nn))


@given(st.data(), st.integers(1, 13), st.integers(1, 5))
def test_state_feedback(data: st.DataObject, n: int, m: int) -> None:
    gain = data.draw(hostile((m, n)))
    x_ref = data.draw(st.one_of(st.none(), hostile((n,))))
    u_ref = data.draw(st.one_of(st.none(), hostile((m,))))
    feedback = documented(lambda: ballbot.StateFeedback(gain, x_ref, u_ref))
    if feedback is not None:
        documented(lambda: feedback.update(data.draw(any_float), data.draw(any_float), data.draw(hostile((n,)))))
        for model in MODELS.values():
            documented(lambda: model.simulate(np.zeros(model.STATE_SIZE), 0.01, feedback))


@given(st.data(), st.lists(any_float, min_size=5, max_size=5), st.lists(some_float, min_size=4, max_size=4))
def test_pid(data: st.DataObject, gains: list[float], bandwidths: list[float]) -> None:
    pid_gains = documented(
        lambda: ballbot.PidGains(gains[0], gains[1], gains[2], derivative_filter=gains[3], output_limit=gains[4])
    )
    model = data.draw(st.sampled_from([*MODELS.values(), None]))
    g = pid_gains if pid_gains is not None else ballbot.PidGains(1.0)
    candidates = [
        documented(lambda: ballbot.BallbotPid(model, g, g)),  # type: ignore[arg-type]
        documented(lambda: ballbot.BallbotPid.pole_placement(model, bandwidths[0], bandwidths[1])),  # type: ignore[arg-type]
        documented(lambda: ballbot.BallbotPid.position_hold(model, *bandwidths)),  # type: ignore[arg-type]
    ]
    for pid in candidates:
        if pid is None:
            continue
        documented(lambda: pid.update(data.draw(any_float), data.draw(any_float), data.draw(hostile((10,)))))
        documented(lambda: setattr(pid, "heading_target", data.draw(any_float)))
        documented(lambda: setattr(pid, "position_target", (data.draw(any_float), data.draw(any_float))))


@given(st.data())
def test_model_constructors(data: st.DataObject) -> None:
    for cls, model in [(ballbot.Ballbot, MODELS["Ballbot"]), (ballbot.ThesisBallbot, MODELS["ThesisBallbot"])]:
        names = sorted(model.params)
        chosen = data.draw(st.lists(st.sampled_from(names), max_size=3, unique=True))
        kwargs = {name: data.draw(any_float) for name in chosen}
        documented(lambda: cls(**kwargs))
    # Any wheel set, given to the constructor or over a robot file.
    degrees = data.draw(st.one_of(st.none(), hostile((3,), (4,), (6,), (2,), (7,))))
    names = sorted(MODELS["Ballbot"].params)
    chosen = data.draw(st.lists(st.sampled_from(names), max_size=2, unique=True))
    kwargs = {name: data.draw(st.one_of(st.just(MODELS["Ballbot"].params[name]), any_float)) for name in chosen}
    for build in (
        lambda: ballbot.Ballbot(**kwargs, wheel_azimuths_deg=degrees),
        lambda: ballbot.Ballbot.from_robot(data.draw(st.sampled_from(ROBOT_NAMES)), **kwargs, wheel_azimuths_deg=degrees),
    ):
        robot = documented(build)
        if robot is not None:
            assert robot.INPUT_SIZE == robot.wheel_azimuths.shape[0] == robot.wheel_speeds(np.zeros(10)).shape[0]
            if degrees is not None:
                assert robot.INPUT_SIZE == np.size(degrees)
    names = sorted(MODELS["Cart"].params)
    chosen = data.draw(st.lists(st.sampled_from(names), max_size=3, unique=True))
    kwargs = {name: data.draw(any_float) for name in chosen}
    contact = data.draw(st.sampled_from(["no_slip", "free", "slippery"]))
    documented(lambda: ballbot.Cart(contact=contact, **kwargs))  # type: ignore[arg-type]


@given(st.data(), st.booleans())
def test_envs(data: st.DataObject, vector: bool) -> None:
    options = {
        name: data.draw(st.one_of(st.just(default), any_float))
        for name, default in [("control_rate", 100.0), ("max_torque", 2.0), ("max_tilt", 0.35), ("initial_tilt", 0.05)]
    }
    options["substeps"] = data.draw(st.one_of(st.just(10), st.integers(-2, 3)))
    options["robot"] = data.draw(st.sampled_from([None, *ROBOT_NAMES]))
    num_envs = data.draw(st.integers(1, 3))
    make: Callable[[], Any] = (
        (lambda: ballbot.envs.BalanceVectorEnv(num_envs, **options))
        if vector
        else (lambda: ballbot.envs.BalanceEnv(**options))
    )
    env = documented(make)
    if env is None:
        return
    n = num_envs if vector else 1
    wheels = env.model.INPUT_SIZE
    state_shape = (n, 10) if vector else (10,)
    action_shape = (n, wheels) if vector else (wheels,)
    documented(lambda: env.reset(seed=1, options={"state": data.draw(hostile(state_shape))}))
    env.reset(seed=1)
    for _ in range(3):
        documented(lambda: env.step(data.draw(hostile(action_shape))))


@given(st.data(), st.sampled_from(["balance", "velocity", "other"]), st.booleans())
def test_episode_batch(data: st.DataObject, goal: str, sensed: bool) -> None:
    robot = ballbot.Ballbot.from_robot(data.draw(st.sampled_from(ROBOT_NAMES)))
    size = data.draw(st.integers(1, 3))
    numbers = {name: data.draw(st.one_of(st.just(default), any_float)) for name, default in
               [("dt", 1e-3), ("max_torque", 2.0), ("max_tilt", 0.35), ("arena", 2.0), ("initial_tilt", 0.05)]}
    speed = data.draw(st.one_of(st.none(), st.just(0.5), any_float))
    sensors = {"imu": ballbot.Imu(), "encoders": ballbot.Encoders()} if sensed else {}
    batch = documented(lambda: ballbot.EpisodeBatch(
        robot, size, steps=data.draw(st.integers(0, 3)), max_steps=data.draw(st.integers(0, 5)), goal=goal,
        max_speed=speed, **numbers, **sensors))  # type: ignore[arg-type]
    if batch is None:
        return
    m = robot.INPUT_SIZE
    seeds = list(range(size)) if sensed else None
    documented(lambda: batch.reset(data.draw(hostile((size, 10))), seed=1, noise_seeds=seeds))
    batch.reset(np.zeros((size, 10)), seed=1, noise_seeds=seeds)
    documented(lambda: batch.set_commands(data.draw(hostile((size, 2)))))
    for _ in range(3):
        result = documented(lambda: batch.step(data.draw(hostile((size, m)))))
        if result is not None:
            obs, reward, terminated, truncated = result
            high = batch.observation_high
            assert np.all(np.abs(obs) <= high) and np.all(np.isfinite(reward))
            assert terminated.shape == truncated.shape == (size,)


#: Scales of finite states, by state size (the ballbots', the cart's).
finite_states = {
    10: np.array([1.0, 1.0, 0.3, 0.3, 3.0, 0.5, 0.5, 1.0, 1.0, 2.0]),
    6: np.array([3.0, 1.0, 1.0, 2.0, 0.5, 0.5]),
}


@given(model_names, st.data(), st.integers(1, 3))
def test_batch_equals_single_bitwise(name: str, data: st.DataObject, steps: int) -> None:
    model = MODELS[name]
    n, m = model.STATE_SIZE, model.INPUT_SIZE
    # Whole vectors of the batch path's lanes and a rest (test_simd.py runs
    # this test in every instruction set).
    rows = data.draw(st.integers(1, 2 * ballbot.simd()["lanes"] + 3))
    unit = st.floats(-1.0, 1.0, allow_subnormal=True)
    x = data.draw(hnp.arrays(np.float64, (rows, n), elements=unit)) * finite_states[n]
    tau = data.draw(hnp.arrays(np.float64, (rows, m), elements=unit))
    dt = data.draw(st.sampled_from([1e-4, 1e-3, 1e-2]))
    alone = x.copy()
    for i in range(rows):
        for _ in range(steps):
            alone[i] = model.step(alone[i], tau[i], dt)
    assert_bits_equal(model.step_batch(x, tau, dt, steps=steps), alone, f"{name}, {rows} rows")



SCENARIO_PATHS = [
    "model.params.body_mass", "model.params.contact_zenith", "model.robot", "initial.q", "initial.q[2]",
    "initial.q_dot[4]", "simulation.duration", "simulation.integrator.dt", "controller.q[3]", "controller.r",
    "controller.rate", "controller.torque_limit", "disturbance[0].t", "output.state_rate", "description",
]


@given(st.data(), st.lists(st.one_of(st.sampled_from(SCENARIO_PATHS), st.text(max_size=12)), min_size=1, max_size=3))
def test_scenario_overrides(data: st.DataObject, paths: list[str]) -> None:
    # Any value at any path, real or not: a plan or a documented exception.
    scenario = ballbot.Scenario.load("push-recovery")
    overrides = {p: data.draw(st.one_of(hostile((5,), (10,), ()), st.booleans(), st.dictionaries(st.text(max_size=3), any_float, max_size=2))) for p in paths}
    documented(lambda: scenario.with_overrides(overrides).plan())
