"""The hook-and-payload crane: sympy derivation, closed-form modes, energy, simulators, CLI."""

import json
import math

import numpy as np
import pytest

import inputshaping as ish
from inputshaping import cli
from inputshaping.commands import trapezoidal_velocity
from inputshaping.crane import (
    Crane2D,
    DoublePendulumCrane,
    Hoist,
    batch,
    simulate_crane,
    simulate_crane_batch,
)
from inputshaping.crane.double import double_pendulum_frequencies

FS = 100.0
ANGLES = slice(2, 6)


@pytest.fixture(scope="module")
def sympy_model():
    """Lagrange's equations of the double pendulum derived by sympy from T and V alone."""
    sp = pytest.importorskip("sympy")
    t = sp.symbols("t")
    mx, my, m1, m2, g, l2 = sp.symbols("M_x M_y m_1 m_2 g l_2", positive=True)
    fx, fy = sp.symbols("f_x f_y")
    big_l, dl, ddl = sp.symbols("L dL ddL")
    lf = sp.Function("l")(t)
    q = [sp.Function(n)(t) for n in ("x", "y", "a1", "b1", "a2", "b2")]
    x, y, a1, b1, a2, b2 = q

    def e(a, b):
        return sp.Matrix([sp.sin(a) * sp.cos(b), sp.sin(b), -sp.cos(a) * sp.cos(b)])

    p1 = sp.Matrix([x, y, 0]) + lf * e(a1, b1)
    p2 = p1 + l2 * e(a2, b2)
    v1, v2 = p1.diff(t), p2.diff(t)
    kinetic = (mx * x.diff(t) ** 2 + my * y.diff(t) ** 2 + m1 * v1.dot(v1)
               + m2 * v2.dot(v2)) / 2
    lag = kinetic - g * (m1 * p1[2] + m2 * p2[2])
    eom = [sp.diff(lag.diff(qi.diff(t)), t) - lag.diff(qi) - f
           for qi, f in zip(q, [fx, fy, 0, 0, 0, 0], strict=True)]
    qs, qd = sp.symbols("x y a1 b1 a2 b2"), sp.symbols("vx vy wa1 wb1 wa2 wb2")
    qdd = sp.symbols("ax ay ta1 tb1 ta2 tb2")
    subs = {}
    for qi, s1, s2 in zip(q, qd, qdd, strict=True):
        subs[qi.diff(t, 2)] = s2
        subs[qi.diff(t)] = s1
    eom = [ex.subs(subs).subs({lf.diff(t, 2): ddl, lf.diff(t): dl}) for ex in eom]
    eom = [ex.subs(dict(zip(q, qs, strict=True))).subs(lf, big_l) for ex in eom]
    mass = sp.Matrix([[ex.diff(a) for a in qdd] for ex in eom])
    rest = sp.Matrix([ex.subs(dict.fromkeys(qdd, 0)) for ex in eom])
    args = (*qs, *qd, mx, my, m1, m2, l2, g, fx, fy, big_l, dl, ddl)
    return sp.lambdify(args, mass, "numpy"), sp.lambdify(args, rest, "numpy")


def _random_crane(rng):
    return DoublePendulumCrane(*rng.uniform(0.5, 3.0, 2), *rng.uniform(0.2, 3.0, 2),
                               rng.uniform(0.2, 2.0), rng.uniform(0.1, 1.0), 9.81)


def _params(c):
    return (c.trolley_mass_x, c.trolley_mass_y, c.hook_mass, c.payload_mass, c.rigging_length,
            c.gravity)


@pytest.mark.xdist_group("sympy-double-pendulum")  # one worker derives the model once
def test_equations_equal_sympy_with_hoisting_and_forces(sympy_model):
    mass_fn, rest_fn = sympy_model
    rng = np.random.default_rng(3)
    for _ in range(40):
        c = _random_crane(rng)
        s = rng.uniform(-1, 1, 12)
        s[2:6] *= 1.2   # angles up to ~70 degrees
        s[8:12] *= 3.0
        f = rng.uniform(-20, 20, 2)
        rope = (c.rope_length, rng.uniform(-0.5, 0.5), rng.uniform(-2, 2))
        args = (*s, *_params(c), *f, *rope)
        want = np.linalg.solve(np.asarray(mass_fn(*args), dtype=float),
                               -np.asarray(rest_fn(*args), dtype=float).ravel())
        got = c.accelerations(s, f, rope=rope)
        assert np.allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


def test_batch_equations_equal_the_scalar_ones():
    rng = np.random.default_rng(4)
    cranes = [_random_crane(rng) for _ in range(7)]
    dyn = ish.crane.DoublePendulumDynamics.stack(cranes)
    swing = rng.uniform(-1, 1, (8, 7))
    acc = rng.uniform(-2, 2, (2, 7))
    rope = (np.array([c.rope_length for c in cranes]), 0.2, -0.3)
    got = np.array(dyn.swing_acceleration("nonlinear", tuple(swing), tuple(acc), rope))
    for i, c in enumerate(cranes):
        one = c.dynamics().swing_acceleration("nonlinear", tuple(float(v) for v in swing[:, i]),
                                              tuple(float(v) for v in acc[:, i]),
                                              (c.rope_length, 0.2, -0.3))
        assert np.allclose(got[:, i], one, rtol=1e-13, atol=1e-13)


def test_linearization_is_the_derivative_of_the_nonlinear_model():
    rng = np.random.default_rng(5)
    for _ in range(10):
        c = _random_crane(rng)
        dyn = c.dynamics()
        rope = (c.rope_length, rng.uniform(-0.5, 0.5), rng.uniform(-2, 2))
        u = tuple(rng.uniform(-1, 1, 2))
        direction = rng.uniform(-1, 1, 8)
        eps = 1e-6
        nl = [np.array(dyn.swing_acceleration("nonlinear", tuple(sign * eps * direction),
                                              u, rope)) for sign in (1, -1)]
        lin = [np.array(dyn.swing_acceleration("linear", tuple(sign * eps * direction), u,
                                               rope)) for sign in (1, -1)]
        # the same value at rest and the same first derivative (central differences)
        assert np.allclose((nl[0] + nl[1]) / 2, (lin[0] + lin[1]) / 2, atol=1e-9)
        assert np.allclose((nl[0] - nl[1]) / (2 * eps), (lin[0] - lin[1]) / (2 * eps),
                           rtol=1e-6, atol=1e-6)


@pytest.mark.xdist_group("sympy-double-pendulum")  # one worker derives the model once
def test_natural_frequencies_equal_sympy_linearization(sympy_model):
    mass_fn, rest_fn = sympy_model
    rng = np.random.default_rng(6)
    for _ in range(20):
        c = _random_crane(rng)
        zero = np.zeros(12)
        base = (*_params(c), 0.0, 0.0, c.rope_length, 0.0, 0.0)
        mass = np.asarray(mass_fn(*zero, *base), dtype=float)[2:, 2:]
        # stiffness: the restoring terms are linear in the angles near rest (central diff.)
        stiff = np.zeros((4, 4))
        for j in range(4):
            d = np.zeros(12)
            d[2 + j] = 1e-6
            hi = np.asarray(rest_fn(*d, *base), dtype=float).ravel()[2:]
            lo = np.asarray(rest_fn(*(-d), *base), dtype=float).ravel()[2:]
            stiff[:, j] = (hi - lo) / 2e-6
        w2 = np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real)
        want = np.sqrt(w2) / (2 * np.pi)   # each mode twice: the X and the Y axis
        f = c.natural_frequencies
        assert f[0] < f[1]
        assert np.allclose(want, np.repeat(f, 2), rtol=1e-7)


def test_natural_frequencies_limits_and_monotonicity():
    l1, l2 = 0.9, 0.4
    tiny, huge = double_pendulum_frequencies(l1, l2, [1e-9, 1e9]).T
    # no payload: the hook on l1, the rigging as its own pendulum; no hook: one pendulum
    assert np.allclose(tiny, np.sqrt(9.81 / np.array([l1, l2]))
                       / (2 * np.pi), rtol=1e-6)
    assert huge[0] == pytest.approx(math.sqrt(9.81 / (l1 + l2)) / (2 * math.pi), rel=1e-6)
    assert huge[1] > 100 * huge[0]   # the light hook between two taut links: fast
    # a longer cable lowers both modes
    f = double_pendulum_frequencies(np.linspace(0.3, 2.0, 9), l2, 2.0)
    assert np.all(np.diff(f, axis=1) < 0)
    assert np.all(f[0] < f[1])


def test_free_swing_in_each_mode_has_its_frequency():
    c = DoublePendulumCrane(hook_mass=0.7, payload_mass=1.4, rope_length=0.9,
                            rigging_length=0.35)
    dyn = c.dynamics()
    # the mode shapes of the linear x-axis model (trolley held): its 2 x 2 swing Jacobian
    unit = [(1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)]   # a1 = 1, then a2 = 1
    cols = [np.array(dyn.swing_acceleration("linear", (*a, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0),
                                            (c.rope_length, 0.0, 0.0)))[[0, 2]] for a in unit]
    w2, shapes = np.linalg.eig(-np.column_stack(cols))
    order = np.argsort(w2.real)
    for mode, f_want in zip(order, c.natural_frequencies, strict=True):
        shape = shapes[:, mode].real * 1e-3 / np.abs(shapes[:, mode]).max()
        r = simulate_crane(c, [0.0, 0.0], None, 1000.0, duration=6.0,
                           initial_swing=(shape[0], 0.0, shape[1], 0.0))
        th = r.angles[0]
        up = np.flatnonzero((th[:-1] < 0) & (th[1:] >= 0))
        crossing = r.time[up] - th[up] / (th[up + 1] - th[up]) / 1000.0
        f_sim = (up.size - 1) / (crossing[-1] - crossing[0])
        assert f_sim == pytest.approx(f_want, rel=2e-5)
        # the other mode is not excited: the rigging keeps its ratio to the cable
        ratio = r.angles[2] / np.where(np.abs(th) > 2e-4, th, np.nan)
        assert np.nanmax(np.abs(ratio - shape[1] / shape[0])) < 1e-3 * abs(shape[1] / shape[0])


def test_energy_is_conserved_in_free_swing():
    c = DoublePendulumCrane()
    r = simulate_crane(c, [0.0, 0.0], None, FS, drive="force", kp=0.0, kd=0.0,
                       initial_swing=(0.5, 0.3, -0.4, 0.2), duration=8.0)
    e = r.energy
    assert np.abs(r.trolley).max() > 0.05       # the trolleys move, pushed by the cable
    assert np.abs(r.angles[2:] - r.angles[:2]).max() > 0.3   # the links do swing apart
    assert np.abs(e - e[0]).max() < 1e-8 * abs(e[0])
    hoisted = simulate_crane(c, [0.0, 0.0], None, FS, drive="force", kp=0.0, kd=0.0,
                             initial_swing=(0.3, 0.0), duration=6.0,
                             rope=Hoist(0.8, 0.5, 1.0, 2.0))
    assert abs(hoisted.energy[-1] - hoisted.energy[0]) > 1e-3   # the winch does work


def test_payload_geometry_and_swing_names():
    c = DoublePendulumCrane()
    v = trapezoidal_velocity(1.0, 0.4, 0.5, FS)
    r = simulate_crane(c, v, 0.5 * v, FS)
    assert r.angles.shape == (4, r.time.size)
    assert r.angle_rates.shape == r.angles.shape
    assert np.array_equal(r.hook_swing, r.angles[:2])
    assert np.array_equal(r.payload_swing, r.angles[2:])
    hook = np.vstack([r.trolley, np.zeros(r.time.size)]) + c.rope_length * np.stack([
        np.sin(r.angles[0]) * np.cos(r.angles[1]), np.sin(r.angles[1]),
        -np.cos(r.angles[0]) * np.cos(r.angles[1])])
    assert np.allclose(np.linalg.norm(r.payload - hook, axis=0), c.rigging_length)
    m = r.metrics()
    after = r.time > r.command_end
    assert m["residual_payload_swing_x"] == pytest.approx(np.abs(r.angles[2, after]).max())
    assert m["residual_swing_y"] == pytest.approx(np.abs(r.angles[1, after]).max())
    assert "residual_payload_swing_x" not in simulate_crane(Crane2D(), v, None, FS).metrics()


def test_linear_and_nonlinear_agree_for_small_swings_and_differ_for_large():
    c = DoublePendulumCrane()
    diffs = []
    for scale in (0.02, 1.0):
        v = trapezoidal_velocity(1.0 * scale, 0.4 * scale, 0.5 * scale, FS)
        nl, lin = (simulate_crane(c, v, v, FS, model=m) for m in ("nonlinear", "linear"))
        diffs.append(np.abs(nl.angles - lin.angles).max() / np.abs(nl.angles).max())
    assert diffs[0] < 1e-3
    assert diffs[1] > 10 * diffs[0]


@pytest.mark.parametrize("drive", ["kinematic", "force"])
def test_batch_agrees_with_solve_ivp(drive):
    cranes = [DoublePendulumCrane(rope_length=0.7), DoublePendulumCrane(
        hook_mass=1.0, payload_mass=0.8, rope_length=1.0, rigging_length=0.5)]
    v = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in (0.8, 1.2)]
    hoists = [Hoist(0.7, 0.5, 0.5, 2.0), None]
    # a 2 Hz servo: the force drive's RK4 steps follow the fastest dynamics (kept short here)
    opts = {"drive": drive, "duration": 5.0, "servo_frequency": 2.0}
    b = simulate_crane_batch(cranes, v, [0.5 * x for x in v], FS, rope=hoists,
                             initial_swing=[(0.05, 0.0, 0.1, -0.02)] * 2, **opts)
    assert b.states.shape == (2, 12, 501)
    assert b.angles.shape == (2, 4, 501)
    for i in range(2):
        ref = simulate_crane(cranes[i], v[i], 0.5 * v[i], FS, rope=hoists[i],
                             initial_swing=(0.05, 0.0, 0.1, -0.02), **opts)
        one = b.response(i)
        assert np.abs(one.angles - ref.angles).max() < 1e-5
        assert np.abs(one.trolley - ref.trolley).max() < 1e-6
        for key in ("residual_payload_swing_x", "residual_swing_y", "max_payload_swing_y"):
            assert b.metrics[key][i] == pytest.approx(getattr(ref, key), abs=1e-5)
        assert np.allclose(b.payload[i], ref.payload, atol=1e-5)


def test_batch_by_chunks_is_bit_identical():
    """The chunked batch (crane/chunked.py) sizes the run as the whole batch does."""
    cranes = [DoublePendulumCrane(rope_length=x) for x in (0.5, 0.7, 0.9)]
    v = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in (0.6, 0.8, 1.0)]
    opts = {"rope": [None, Hoist(0.7, 0.5, 0.2, 1.0), None], "initial_swing": (0.02, 0.0)}
    whole = simulate_crane_batch(cranes, v, None, FS, **opts)
    parts = simulate_crane_batch(cranes, v, None, FS, chunk=2, **opts)
    assert np.array_equal(whole.states, parts.states)
    assert whole.substeps == parts.substeps
    for key, value in whole.metrics.items():
        assert np.array_equal(value, parts.metrics[key]), key


@pytest.mark.parametrize("hoisting", [False, True])
def test_compiled_kernel_equals_numpy_path(hoisting, monkeypatch):
    """The C kernel of the double pendulum gives full_rk4's states and metrics."""
    rng = np.random.default_rng(8 + hoisting)
    cranes = [_random_crane(rng) for _ in range(5)]
    vx = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in rng.uniform(0.2, 1.0, 5)]
    vy = [trapezoidal_velocity(d, 0.3, 0.6, FS) for d in rng.uniform(0.2, 1.0, 5)]
    hoists = [None, *(Hoist(c.rope_length, x, 0.2, 1.5)
                      for c, x in zip(cranes[1:], rng.uniform(0.2, 2.0, 4), strict=True))]
    kwargs = {"rope": hoists if hoisting else None, "duration": 3.0,
              "initial_swing": rng.uniform(-0.3, 0.3, (5, 4))}
    assert hasattr(batch.compiled_kernel().lib, "crane_rk4_double")
    fast = simulate_crane_batch(cranes, vx, vy, FS, **kwargs)
    monkeypatch.setattr(batch, "compiled_kernel", lambda: None)
    ref = simulate_crane_batch(cranes, vx, vy, FS, **kwargs)
    assert np.abs(ref.states[:, ANGLES]).max() > 0.2   # real swings
    assert np.allclose(fast.states, ref.states, rtol=0.0, atol=1e-12)
    for name, value in ref.metrics.items():
        assert np.allclose(fast.metrics[name], value, rtol=0.0, atol=1e-12), name


def test_default_run_length_follows_the_slow_mode():
    c = DoublePendulumCrane(rope_length=1.0, rigging_length=1.0)
    v = trapezoidal_velocity(0.5, 0.4, 0.5, FS)
    r = simulate_crane(c, v, None, FS)
    slow = 1 / c.natural_frequencies[0]
    assert 3 * slow > ish.crane.swing_tail(1.0)   # longer than three periods of l1 alone
    assert r.time.size == v.size + 1 + math.ceil(3 * slow * FS)
    assert simulate_crane_batch(c, v, None, FS).time.size == r.time.size


@pytest.mark.parametrize(("call", "word"), [
    (lambda: DoublePendulumCrane(hook_mass=0.0), "hook_mass"),
    (lambda: DoublePendulumCrane(rigging_length=-1.0), "rigging_length"),
    (lambda: DoublePendulumCrane(rope_length=float("nan")), "rope_length"),
    (lambda: double_pendulum_frequencies(1.0, 1.0, 0.0), "mass_ratio"),
    (lambda: simulate_crane(DoublePendulumCrane(), [0, 1, 0], initial_swing=(1, 2, 3)),
     "initial_swing"),
    (lambda: simulate_crane_batch([DoublePendulumCrane(), Crane2D()], [0, 1, 0]), "cranes"),
    (lambda: simulate_crane_batch(DoublePendulumCrane(), [0, 1, 0],
                                  initial_swing=np.zeros((3, 4))), "initial_swing"),
    (lambda: DoublePendulumCrane().accelerations(np.zeros(12), model="exact"), "model"),
])
def test_bad_inputs_name_the_parameter(call, word):
    with pytest.raises(ish.ParameterError, match=word):
        call()


def test_cli_crane_double_pendulum(tmp_path, capsys):
    out = tmp_path / "run"
    c = DoublePendulumCrane(hook_mass=0.4, payload_mass=1.2, rope_length=0.8,
                            rigging_length=0.3)
    shaper = tmp_path / "two.json"
    ish.save(ish.convolve(*(ish.zvd(f) for f in c.natural_frequencies)), shaper)
    code = cli.main(["crane", "--rope-length", "0.8", "--rigging-length", "0.3",
                     "--hook-mass", "0.4", "--payload-mass", "1.2", "--distance", "1.0",
                     "--shaper", str(shaper), "-o", str(out)])
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("residual_swing_x_deg", "residual_payload_swing_x_deg"):
        assert metrics["shaped"][key] < 0.05 * metrics["unshaped"][key]
    assert (out / "swing.png").stat().st_size > 1000
    text = capsys.readouterr().out
    assert "payload below the hook" in text
    assert "0.4 kg" in text


@pytest.mark.parametrize("argv", [
    ["--hook-mass", "0.5"],                                  # hook without rigging
    ["--rigging-length", "0"],
    ["--rigging-length", "0.3", "--hook-mass", "-1"],
    ["--rigging-length", "0.3", "--payload-mass", "nan"],
])
def test_cli_crane_double_bad_input(argv, capsys, tmp_path):
    out = tmp_path / "never"
    assert cli.main(["crane", "--rope-length", "0.8", "--distance", "1", *argv, "-o",
                     str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err
    assert "\n" not in err
    assert not out.exists()


@pytest.mark.reproduction("double_pendulum")
def test_reproduction_double_pendulum(reproduction):
    from inputshaping.reproduce import PAPERS, selected

    assert "double_pendulum" in selected("all")
    assert PAPERS["double_pendulum"] == ".double_pendulum"
    folder = reproduction.folder
    claims = {c.claim: c for c in reproduction.claims}
    rows = json.loads((folder / "table.json").read_text())["rows"]
    single = [r for r in rows if not r["two_mode"]]
    double = [r for r in rows if r["two_mode"]]
    assert len(single) == 3
    assert len(double) == 5
    # what a single-mode shaper leaves of mode 2, against what the two-mode ones leave
    assert min(r["mode2_left"] for r in single) > 0.5
    assert max(r["mode2_left"] for r in double) < 0.06
    assert max(r["mode1_left"] for r in rows) < 0.06
    assert claims["two-mode shapers remove both modes"].holds
    assert claims["a single-mode shaper leaves most of the second mode"].holds
    # the measured residuals follow the linear prediction where it is small
    for r in double:
        for k in (1, 2):
            assert abs(r[f"mode{k}_left"] - r[f"mode{k}_linear"]) < 0.01
    for r in rows:
        assert r["distance_error"] < 1e-6
    for name in ("claims.json", "report.md", "swing.png", "modes.png"):
        assert (folder / name).stat().st_size > 500
