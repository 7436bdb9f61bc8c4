"""The crane model against a sympy derivation, energy, linearization, integrators, metrics, CLI."""

import json
import math

import numpy as np
import pytest

import inputshaping as ish
from inputshaping import cli
from inputshaping.commands import shape_velocity, trapezoidal_velocity
from inputshaping.crane import (
    Crane2D,
    CraneDynamics,
    Hoist,
    SampledRope,
    batch,
    simulate_crane,
    simulate_crane_batch,
    swing_tail,
)

FS = 100.0


@pytest.fixture(scope="module")
def sympy_model():
    """Lagrange's equations derived by sympy, independent of the hand-written ones."""
    sp = pytest.importorskip("sympy")
    t = sp.symbols("t")
    mx, my, m, g = sp.symbols("M_x M_y m g", positive=True)
    fx, fy = sp.symbols("f_x f_y")
    L, dL, ddL = sp.symbols("L dL ddL")
    lf = sp.Function("l")(t)
    q = [sp.Function(n)(t) for n in ("x", "y", "thx", "thy")]
    x, y, thx, thy = q
    p = sp.Matrix([x + lf * sp.sin(thx) * sp.cos(thy), y + lf * sp.sin(thy),
                   -lf * sp.cos(thx) * sp.cos(thy)])
    pd = p.diff(t)
    T = (mx * x.diff(t) ** 2 + my * y.diff(t) ** 2 + m * pd.dot(pd)) / 2
    lag = T - m * g * p[2]
    forces = [fx, fy, 0, 0]
    eom = [sp.diff(lag.diff(qi.diff(t)), t) - lag.diff(qi) - f
           for qi, f in zip(q, forces, strict=True)]
    qs = sp.symbols("x y thx thy")
    qd = sp.symbols("vx vy wx wy")
    qdd = sp.symbols("ax ay tx ty")
    subs = {}
    for qi, s1, s2 in zip(q, qd, qdd, strict=True):
        subs[qi.diff(t, 2)] = s2
        subs[qi.diff(t)] = s1
    subs2 = {lf.diff(t, 2): ddL, lf.diff(t): dL}
    eom = [sp.expand(e.subs(subs).subs(subs2)) for e in eom]
    eom = [e.subs(dict(zip(q, qs, strict=True))).subs(lf, L) for e in eom]
    mass = sp.Matrix([[e.diff(a) for a in qdd] for e in eom])
    rest = sp.Matrix([e.subs(dict.fromkeys(qdd, 0)) for e in eom])
    args = (*qs, *qd, mx, my, m, g, fx, fy, L, dL, ddL)
    return (sp.lambdify(args, mass, "numpy"), sp.lambdify(args, rest, "numpy"),
            sp.lambdify((*args, *qdd), sp.Matrix(eom), "numpy"))


def _random_states(rng, n):
    s = rng.uniform(-1, 1, (8, n))
    s[2:4] *= 1.2   # angles up to ~70 degrees
    s[6:8] *= 3.0
    return s


@pytest.mark.xdist_group("sympy-crane")  # one worker derives the model once
def test_hand_written_equations_equal_sympy(sympy_model):
    mass_fn, rest_fn, _ = sympy_model
    rng = np.random.default_rng(1)
    states = _random_states(rng, 50)
    for k in range(states.shape[1]):
        c = Crane2D(*rng.uniform(0.5, 3.0, 3), rng.uniform(0.2, 2.0), 9.81)
        f = rng.uniform(-20, 20, 2)
        rope = (c.rope_length, rng.uniform(-0.5, 0.5), rng.uniform(-2, 2))
        args = (*states[:, k], c.trolley_mass_x, c.trolley_mass_y, c.payload_mass, c.gravity,
                *f, *rope)
        want = np.linalg.solve(np.asarray(mass_fn(*args), dtype=float),
                               -np.asarray(rest_fn(*args), dtype=float).ravel())
        got = c.accelerations(states[:, k], f, rope=rope)
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@pytest.mark.xdist_group("sympy-crane")  # one worker derives the model once
def test_kinematic_swing_satisfies_sympy_angle_equations(sympy_model):
    _, _, eom_fn = sympy_model
    rng = np.random.default_rng(2)
    c = Crane2D()
    dyn = c.dynamics()
    for s in _random_states(rng, 30).T:
        acc = tuple(rng.uniform(-3, 3, 2))
        rope = (rng.uniform(0.2, 2.0), rng.uniform(-0.5, 0.5), rng.uniform(-2, 2))
        tx, ty = dyn.swing_acceleration("nonlinear", (s[2], s[3], s[6], s[7]), acc, rope)
        res = np.asarray(eom_fn(*s, c.trolley_mass_x, c.trolley_mass_y, c.payload_mass,
                                c.gravity, 0.0, 0.0, *rope, *acc, tx, ty), dtype=float).ravel()
        assert np.abs(res[2:]).max() < 1e-12 * max(1.0, np.abs([tx, ty]).max())


def test_energy_is_conserved_without_input():
    c = Crane2D()
    r = simulate_crane(c, [0.0, 0.0], None, FS, drive="force", kp=0.0, kd=0.0,
                       initial_swing=(0.5, 0.3), duration=10.0)
    e = r.energy
    assert np.abs(r.trolley).max() > 0.1      # the trolleys do move, pushed by the rope
    assert np.abs(e - e[0]).max() < 1e-8 * abs(e[0])


def test_energy_changes_when_hoisting():
    c = Crane2D()
    r = simulate_crane(c, [0.0, 0.0], None, FS, drive="force", kp=0.0, kd=0.0,
                       initial_swing=(0.3, 0.0), duration=6.0, rope=Hoist(0.8, 0.5, 1.0, 2.0))
    assert abs(r.energy[-1] - r.energy[0]) > 1e-3


def test_natural_frequency_table1():
    assert Crane2D().natural_frequency == pytest.approx(0.5573, abs=1e-4)
    assert 2 * math.pi * Crane2D().natural_frequency == pytest.approx(3.5018, abs=1e-4)


def test_kinematic_trolley_follows_command_exactly():
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    r = simulate_crane(Crane2D(), v, 0.5 * v, FS)
    pos = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2) / FS])
    assert np.allclose(r.trolley[0, :pos.size], pos, atol=1e-12)
    assert r.target == pytest.approx((1.2, 0.6), abs=1e-12)
    p = r.payload
    assert np.allclose(np.linalg.norm(p - np.vstack([r.trolley, np.zeros(r.time.size)]),
                                      axis=0), 0.8)


def test_linear_and_nonlinear_agree_for_small_swings_and_differ_for_large():
    c = Crane2D()
    small = trapezoidal_velocity(0.05, 0.05, 0.05, FS)        # about 1 degree of swing
    large = trapezoidal_velocity(1.2, 0.4, 0.5, FS)           # about 10 degrees
    diffs = []
    for v in (small, large):
        nl, lin = (simulate_crane(c, v, v, FS, model=m) for m in ("nonlinear", "linear"))
        peak = np.abs(nl.angles).max()
        diffs.append(np.abs(nl.angles - lin.angles).max() / peak)
    assert diffs[0] < 2e-3
    # measured: 6.5 % of the peak swing for the 10-degree move
    assert 0.02 < diffs[1] < 0.15


def test_linear_residual_matches_closed_form():
    c = Crane2D(rope_length=0.7)
    v = trapezoidal_velocity(1.0, 0.3, 0.4, FS)
    r = simulate_crane(c, v, None, FS, model="linear", duration=15.0)
    acc = np.diff(np.concatenate([v, [0.0]])) * FS
    jumps = np.flatnonzero(np.abs(np.diff(np.concatenate([[0.0], acc]))) > 1e-9)
    w = math.sqrt(c.gravity / c.rope_length)
    steps = np.diff(np.concatenate([[0.0], acc]))[jumps]
    amp = abs(np.sum(steps * np.exp(-1j * w * jumps / FS))) / c.gravity
    assert r.residual_swing_x == pytest.approx(amp, rel=1e-3)
    assert r.residual_swing_y == 0.0


def test_zv_shaped_move_has_no_residual_swing_on_linear_model():
    c = Crane2D()
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    shaped = shape_velocity(v, ish.zv(c.natural_frequency), FS).velocity
    un = simulate_crane(c, v, None, FS, model="linear")
    zv = simulate_crane(c, shaped, None, FS, model="linear")
    assert zv.residual_swing_x < 1e-3 * un.residual_swing_x
    assert math.isfinite(zv.settle_time)
    assert not math.isfinite(un.settle_time)
    assert zv.settle_time >= zv.command_end - 1.0
    assert zv.payload_overshoot < un.payload_overshoot


@pytest.mark.parametrize("case", ["kinematic", "shaped-xy", "hoist", "force", "linear"])
def test_batch_agrees_with_solve_ivp(case):
    c = Crane2D(rope_length=0.5)
    v = trapezoidal_velocity(1.0, 0.4, 0.6, FS)
    vy = None
    kwargs = {}
    if case == "shaped-xy":
        v = shape_velocity(v, ish.zvd(0.6), FS).velocity
        vy = 0.7 * v
    elif case == "hoist":
        kwargs["rope"] = Hoist(0.5, 0.3, 0.5, 2.0)
    elif case == "force":
        kwargs["drive"] = "force"
    elif case == "linear":
        kwargs["model"] = "linear"
    ref = simulate_crane(c, v, vy, FS, duration=8.0, **kwargs)
    b = simulate_crane_batch([c, c.with_rope_length(0.9)], v, vy, FS, duration=8.0, **kwargs)
    assert np.abs(b.angles[0] - ref.angles).max() < 1e-6
    assert np.abs(b.states[0, 0:2] - ref.trolley).max() < 1e-6
    one = b.response(0)
    assert one.residual_swing_x == pytest.approx(ref.residual_swing_x, abs=1e-6)
    assert one.max_swing_y == pytest.approx(ref.max_swing_y, abs=1e-6)


def test_batch_scenarios_are_independent():
    lengths = [0.3, 0.8, 1.2]
    v = trapezoidal_velocity(0.5, 0.3, 0.5, FS)
    b = simulate_crane_batch([Crane2D(rope_length=x) for x in lengths], v, None, FS,
                             duration=6.0)
    for i, x in enumerate(lengths):
        single = simulate_crane_batch(Crane2D(rope_length=x), v, None, FS, duration=6.0,
                                      substeps=b.substeps)
        assert np.array_equal(single.angles[0], b.angles[i])


def test_sampled_rope_equals_hoist_profile():
    h = Hoist(0.8, 0.4, 1.0, 3.0)
    t = np.arange(800) / FS
    v = trapezoidal_velocity(1.0, 0.4, 0.5, FS)
    a = simulate_crane(Crane2D(), v, None, FS, rope=h, duration=7.0)
    b = simulate_crane(Crane2D(), v, None, FS, rope=SampledRope(h(t)[0], FS), duration=7.0)
    assert np.abs(a.angles - b.angles).max() < 1e-5
    assert a.rope_length[-1] == pytest.approx(0.4)


def test_force_drive_tracks_command():
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    r = simulate_crane(Crane2D(), v, v, FS, drive="force")
    k = simulate_crane(Crane2D(), v, v, FS)
    assert np.abs(r.trolley - k.trolley).max() < 5e-3
    assert r.force is not None
    assert np.abs(r.force).max() > 1.0
    assert abs(r.residual_swing_x - k.residual_swing_x) < 0.05 * k.residual_swing_x
    heavy = simulate_crane(Crane2D(), v, v, FS, drive="force", kp=5.0, kd=2.0)
    assert np.abs(heavy.trolley - k.trolley).max() > 10 * np.abs(r.trolley - k.trolley).max()


def test_metrics_and_plot(tmp_path):
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    r = simulate_crane(Crane2D(), v, v, FS)
    m = r.metrics()
    json.dumps(m)
    assert m["command_end"] == pytest.approx((v.size - 2) / FS)
    assert r.max_swing_x > math.radians(5)
    from inputshaping import plot

    for kind in ("swing", "position", "path"):
        plot.save_figure(lambda ax, kind=kind: r.plot(ax=ax, kind=kind), tmp_path / f"{kind}.png")
        assert (tmp_path / f"{kind}.png").stat().st_size > 1000


def test_free_swing_is_the_swing_once_the_trolley_has_stopped():
    """After an IIR-shaped command "ends" the trolley still creeps; the free swing does not."""
    v = trapezoidal_velocity(1.2, 0.4, 0.5, FS)
    crane = Crane2D(rope_length=1.0)
    cheb = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), FS)
    iir = shape_velocity(v, cheb, FS).velocity
    zv = shape_velocity(v, ish.zv(Crane2D().natural_frequency), FS).velocity
    runs = simulate_crane_batch(crane, [iir, zv], [iir, zv], FS, duration=20.0)
    long = simulate_crane_batch(crane, [iir], [iir], FS, duration=60.0)
    m = runs.metrics
    # the free pendulum, independently: amplitude sqrt(th^2 + (th'/w)^2) at the last sample
    w = math.sqrt(crane.gravity / crane.rope_length)
    th, rate = long.states[0, 2, -1], long.states[0, 6, -1]
    amplitude = math.hypot(th, rate / w)
    assert long.metrics["free_swing_x"][0] == pytest.approx(amplitude, rel=2e-3)
    # 20 s already reach the asymptote (the tail has died out) ...
    assert m["free_swing_x"][0] == pytest.approx(amplitude, rel=0.02)
    # ... while the swing after the command's "end" still holds the tail's (twice as large)
    assert m["residual_swing_x"][0] > 2 * m["free_swing_x"][0]
    # an impulse-shaped command stops the trolley exactly: the two agree
    assert m["free_swing_x"][1] == pytest.approx(m["residual_swing_x"][1], rel=0.01)
    r = runs.response(0)
    assert r.free_swing_y == pytest.approx(float(m["free_swing_y"][0]))
    assert r.metrics()["free_swing_x"] == pytest.approx(float(m["free_swing_x"][0]))
    single = simulate_crane(crane, iir, iir, FS, duration=20.0)
    # solve_ivp against the batch RK4: the same metric from another integrator
    assert single.free_swing_x == pytest.approx(float(m["free_swing_x"][0]), rel=1e-3)


@pytest.mark.parametrize(("call", "match"), [
    (lambda: Crane2D(rope_length=0.0), "rope_length"),
    (lambda: Crane2D(payload_mass=-1), "payload_mass"),
    (lambda: Hoist(0.8, -0.1), "end_length"),
    (lambda: Hoist(0.8, 0.4, duration=0), "duration"),
    (lambda: SampledRope([0.8, 0.0], FS), "lengths"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], model="exact"), "model"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], drive="magic"), "drive"),
    (lambda: simulate_crane(Crane2D(), [[0, 1, 0]]), "velocity_x"),
    (lambda: simulate_crane(Crane2D(), [0, np.nan, 0]), "velocity_x"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], fs=0), "fs"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], duration=-1), "duration"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], drive="force", kp=-1), "kp"),
    (lambda: simulate_crane(Crane2D(), [0, 1, 0], rope=0.5), "rope"),
    (lambda: simulate_crane_batch([Crane2D()] * 2, np.zeros((3, 5))), "scenarios"),
    (lambda: simulate_crane_batch(Crane2D(), [0, 1, 0], substeps=0), "substeps"),
    (lambda: simulate_crane_batch(Crane2D(), np.zeros((3, 5)), np.zeros((2, 5))), "scenarios"),
    (lambda: simulate_crane_batch(Crane2D(), [0, 1, 0], initial_swing=(1, 2, 3)),
     "initial_swing"),
    (lambda: simulate_crane_batch(Crane2D(), [0, 1, 0], rope=SampledRope([0.8, 0.7], FS)),
     "rope"),
    (lambda: simulate_crane_batch([Crane2D()] * 2, [0, 1, 0], rope=[None] * 3), "scenarios"),
    (lambda: swing_tail(0.0), "rope_length"),
])
def test_bad_input(call, match):
    with pytest.raises(ish.ParameterError, match=match):
        call()


def test_unknown_keyword_is_type_error():
    with pytest.raises(TypeError):
        simulate_crane(Crane2D(), [0, 1, 0], damping=0.1)


def test_cli_crane(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    shaper = tmp_path / "zv.json"
    ish.save(ish.zv(Crane2D().natural_frequency), shaper)
    code = cli.main(["crane", "--rope-length", "0.8", "--distance", "1.2", "--axis", "xy",
                     "--shaper", str(shaper), "--hoist", "0.8", "0.6", "-o", str(out)])
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["shaped"]["residual_swing_x_deg"] < metrics["unshaped"]["residual_swing_x_deg"]
    assert metrics["move"]["relative_error"] == pytest.approx(0.0, abs=1e-9)
    for name in ("swing.png", "position.png", "path.png", "command.png"):
        assert (out / name).stat().st_size > 1000
    assert "residual swing" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["crane", "--rope-length", "-1", "--distance", "1.2"],
    ["crane", "--rope-length", "0.8", "--distance", "0"],
    ["crane", "--rope-length", "0.8", "--distance", "1", "--axis", "z"],
    ["crane", "--rope-length", "0.8", "--distance", "1", "--shaper", "/nonexistent.json"],
    ["crane", "--rope-length", "0.8", "--distance", "1", "-o", "/dev/null/dir"],
])
def test_cli_crane_bad_input(argv, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err
    assert "\n" not in err


@pytest.mark.reproduction("noh1999")
def test_reproduction_noh1999(reproduction):
    from inputshaping.reproduce import PAPERS

    assert PAPERS["noh1999"] == ".noh1999"
    folder, claims = reproduction.folder, reproduction.claims
    saved = json.loads((folder / "claims.json").read_text())
    assert len(saved) == len(claims)
    assert any("eq. (14)" in c["claim"] for c in saved)          # the filter's rows merged
    ratio = next(c for c in claims if c.claim.startswith("... and at most 10 %"))
    assert ratio.holds
    assert ratio.ours <= 0.1
    assert next(c for c in claims if c.claim.startswith("Asymmetric")).holds
    assert next(c for c in claims if c.claim.startswith("Robust to rope length")).holds
    assert next(c for c in claims if c.claim.startswith("Batch RK4")).ours < 1e-6
    rows = json.loads((folder / "table.json").read_text())
    assert {r["shaper"] for r in rows} == {"unshaped", "Cheby2", "ZV", "ZVD", "EI", "CV"}
    for name in ("fig4_command.png", "fig5a_x.png", "fig8b_y.png", "sweep_rope_length.png",
                 "report.md", "filter/fig3_frf.png"):
        assert (folder / name).exists()


@pytest.mark.parametrize("model", ["nonlinear", "linear"])
@pytest.mark.parametrize("hoisting", [False, True])
def test_batch_equations_equal_the_reference_ones(model, hoisting):
    """The batch loop's rewritten equations (divided by l, sin/cos as states) match _swing."""
    rng = np.random.default_rng(7)
    c = Crane2D()
    dyn = c.dynamics()
    n = 200
    th, w = rng.uniform(-1.2, 1.2, (2, n)), rng.uniform(-3, 3, (2, n))
    acc = rng.uniform(-3, 3, (2, n))
    length = rng.uniform(0.2, 2.0, n)
    dl = rng.uniform(-0.5, 0.5, n) if hoisting else np.zeros(n)
    y = np.concatenate([th, w] if model == "linear" else [th, w, np.sin(th), np.cos(th)])
    k = batch.swing_rhs(y, (acc[0] / length, acc[1] / length), c.gravity / length,
                        dl / length if hoisting else None, linear=model == "linear")
    want = dyn.swing_acceleration(model, (th[0], th[1], w[0], w[1]), (acc[0], acc[1]),
                                  (length, dl, 0.0))
    assert np.allclose(k[2:4], want, rtol=1e-12, atol=1e-12)
    assert np.array_equal(k[0:2], w)
    if model == "nonlinear":
        assert np.allclose(k[4:6], np.cos(th) * w, rtol=1e-15)
        assert np.allclose(k[6:8], -np.sin(th) * w, rtol=1e-15)


def test_compiled_kernel_is_built():
    """The C kernel of the batch integrator is in the extension (an installed build has it)."""
    ext = batch.compiled_kernel()
    assert ext is not None
    assert hasattr(ext.lib, "crane_rk4_kinematic")


def _random_batch(rng, nb, hoisting):
    cranes = [Crane2D(rope_length=x, gravity=g)
              for x, g in zip(rng.uniform(0.3, 1.2, nb), rng.uniform(9.7, 9.9, nb), strict=True)]
    vx = [trapezoidal_velocity(d, 0.4, 0.5, FS) for d in rng.uniform(0.2, 2.0, nb)]
    vy = [shape_velocity(trapezoidal_velocity(d, 0.3, 0.6, FS), ish.zv(0.6), FS).velocity
          for d in rng.uniform(0.2, 2.0, nb)]
    hoists = None
    if hoisting:  # every third scenario keeps its rope
        hoists = [None if i % 3 == 0 else Hoist(c.rope_length, l1, t0, dur)
                  for i, (c, l1, t0, dur) in enumerate(zip(
                      cranes, rng.uniform(0.3, 1.2, nb), rng.uniform(0.0, 3.0, nb),
                      rng.uniform(0.5, 3.0, nb), strict=True))]
    return cranes, vx, vy, hoists, rng.uniform(-0.3, 0.3, (nb, 2))


@pytest.mark.parametrize("model", ["nonlinear", "linear"])
@pytest.mark.parametrize("hoisting", [False, True])
@pytest.mark.parametrize("substeps", [None, 3])
def test_compiled_kernel_equals_numpy_path(model, hoisting, substeps, monkeypatch):
    """The C kernel gives the numpy reference's states and metrics (13 scenarios: 2 blocks)."""
    rng = np.random.default_rng(11 + hoisting)
    cranes, vx, vy, hoists, th0 = _random_batch(rng, 13, hoisting)
    kwargs = {"model": model, "rope": hoists, "substeps": substeps, "initial_swing": th0,
              "duration": 9.0}
    fast = simulate_crane_batch(cranes, vx, vy, FS, **kwargs)
    monkeypatch.setattr(batch, "compiled_kernel", lambda: None)
    ref = simulate_crane_batch(cranes, vx, vy, FS, **kwargs)
    assert np.abs(ref.angles).max() > 0.1  # real swings (initial 0.3 rad, 2 m moves)
    assert np.allclose(fast.states, ref.states, rtol=0.0, atol=1e-12)
    assert np.allclose(fast.target, ref.target, rtol=0.0, atol=1e-12)
    for name, value in ref.metrics.items():
        assert np.allclose(fast.metrics[name], value, rtol=0.0, atol=1e-12), name


def test_numpy_fallback_agrees_with_solve_ivp(monkeypatch):
    """Without the extension the numpy path runs, and it is still accurate."""
    monkeypatch.setattr(batch, "compiled_kernel", lambda: None)
    c = Crane2D(rope_length=0.5)
    v = trapezoidal_velocity(1.0, 0.4, 0.6, FS)
    ref = simulate_crane(c, v, 0.5 * v, FS, duration=8.0)
    b = simulate_crane_batch(c, v, 0.5 * v, FS, duration=8.0)
    assert np.abs(b.angles[0] - ref.angles).max() < 1e-6


def test_simulation_length_is_capped_before_allocating():
    v = ish.trapezoidal_velocity(1.0, 0.4, 0.5, 100.0)
    with pytest.raises(ish.ParameterError, match="the simulation would have"):
        ish.simulate_crane(ish.Crane2D(rope_length=1e11), v, fs=100.0)
    with pytest.raises(ish.ParameterError, match="the simulation would have"):
        ish.simulate_crane_batch([ish.Crane2D()], [v], fs=100.0, duration=1e9)


def test_swing_tail_is_the_default_run_length():
    """3 small-swing periods of the longest rope after the command, at least 5 s."""
    assert swing_tail(1.2, 9.81) == pytest.approx(3 * 2 * math.pi * math.sqrt(1.2 / 9.81))
    assert swing_tail(0.2) == 5.0  # 3 periods would be 2.7 s
    v = trapezoidal_velocity(1.0, 0.4, 0.5, FS)
    r = simulate_crane(Crane2D(rope_length=1.2), v, None, FS)
    assert r.time.size == v.size + 1 + math.ceil(swing_tail(1.2) * FS)
    hoisted = simulate_crane_batch(Crane2D(rope_length=0.3), v, None, FS,
                                   rope=Hoist(0.3, 1.5, 0.0, 2.0))
    assert hoisted.time.size == v.size + 1 + math.ceil(swing_tail(1.5) * FS)


def _lane(values, i):
    return tuple(float(x[i]) if np.ndim(x) else x for x in values)


def test_stacked_dynamics_equal_each_crane():
    """The batch's (B,) dynamics give, lane by lane, what each crane's float dynamics give."""
    rng = np.random.default_rng(3)
    cranes = [Crane2D(*rng.uniform(0.5, 3.0, 3), rope_length=1.0, gravity=g)
              for g in rng.uniform(9.7, 9.9, 5)]
    stacked = CraneDynamics.stack(cranes)
    swing = tuple(rng.uniform(-1, 1, (4, 5)))
    force, rope = tuple(rng.uniform(-5, 5, (2, 5))), (rng.uniform(0.3, 1.5, 5), 0.2, -0.1)
    for model in ("nonlinear", "linear"):
        acc = stacked.trolley_acceleration(model, swing, force, rope)
        tx, ty = stacked.swing_acceleration(model, swing, acc, rope)
        for i, c in enumerate(cranes):
            one = c.dynamics()
            a1 = one.trolley_acceleration(model, _lane(swing, i), _lane(force, i), _lane(rope, i))
            assert np.allclose([acc[0][i], acc[1][i]], a1, rtol=1e-14, atol=0)
            s1 = one.swing_acceleration(model, _lane(swing, i), a1, _lane(rope, i))
            assert np.allclose([tx[i], ty[i]], s1, rtol=1e-13, atol=1e-15)


def test_plot_crane_response_draws_every_kind():
    from inputshaping import plot

    r = simulate_crane(Crane2D(), trapezoidal_velocity(0.5, 0.4, 0.5, FS), None, FS)
    assert len(plot.crane_response(r, kind="swing", label="a")) == 2
    assert len(plot.crane_response(r, kind="position")) == 4
    assert len(r.plot(kind="path")) == 1
    with pytest.raises(ish.ParameterError, match="kind"):
        plot.crane_response(r, kind="surface")
