"""Monte Carlo of a shaper over an uncertain plant: a vibration mode or an overhead crane."""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inputshaping import _validation as check
from inputshaping.parallel import TASKS_PER_WORKER, map_chunks, worker_count
from inputshaping.study import draws

# scenarios per chunk: a mode evaluates whole 4096-blocks, a crane chunk holds its states
DEFAULT_CHUNK = {"mode": 65_536, "crane": 512}
# the fewest scenarios a task runs, whatever its chunks: a mode's V of 32 blocks is ~30 ms,
# a hundred times a process pool's cost of a task (0.2-0.4 ms CPU)
TASK_LEAST = {"mode": 32 * draws.BLOCK, "crane": 1}
# the most, so that a task's memory stays bounded and progress keeps coming: ~0.3 s of V
# (~100 MB of draws and temporaries), ~1.5 s of crane simulation
TASK_MOST = {"mode": 256 * draws.BLOCK, "crane": 8192}
MAX_SCENARIOS = 20_000_000  # the table holds ~12 float64 columns: 2 GB at this size

# parameter -> (low, high, closed_low): the range a drawn value must stay in
MODE_PARAMETERS = {"frequency": (0.0, math.inf, False), "damping": (0.0, 1.0, True)}
CRANE_PARAMETERS = {
    "rope_length": (0.0, math.inf, False), "payload_mass": (0.0, math.inf, False),
    "trolley_mass_x": (0.0, math.inf, False), "trolley_mass_y": (0.0, math.inf, False),
    "gravity": (0.0, math.inf, False),
    "initial_swing_x": (-math.pi / 2, math.pi / 2, False),
    "initial_swing_y": (-math.pi / 2, math.pi / 2, False),
}
_CRANE_FIELDS = ("trolley_mass_x", "trolley_mass_y", "payload_mass", "rope_length", "gravity")
# the crane metrics kept in the table (command_end is the same for every scenario)
CRANE_QUANTITIES = ("residual_swing", "max_swing", "residual_swing_x", "residual_swing_y",
                    "max_swing_x", "max_swing_y", "settle_time", "finish_time",
                    "payload_overshoot")
_UNITS = {"residual_vibration": "", "payload_overshoot": " [m]", "settle_time": " [s]",
          "finish_time": " [s]", "frequency": " [Hz]", "damping": "", "rope_length": " [m]",
          "payload_mass": " [kg]", "trolley_mass_x": " [kg]", "trolley_mass_y": " [kg]",
          "gravity": " [m/s^2]"}


@dataclass(frozen=True)
class _Setup:
    """Everything a chunk needs, picklable (sent to the workers).

    It pickles once (the bytes are kept) and a process unpickles each distinct setup once
    (:func:`_received`): every chunk of a study carries the same setup, and unpickling the
    shaper and the distributions for each of them cost more than a 4096-scenario chunk's
    draws.
    """

    system: str
    seed: int
    n: int
    dists: dict[str, draws.Distribution]
    shaper: Any = None
    crane: Any = None
    velocity: NDArray[np.float64] | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __reduce__(self) -> tuple[Any, tuple[bytes]]:
        payload = self.__dict__.get("_payload")
        if payload is None:
            payload = pickle.dumps(tuple(getattr(self, f.name) for f in fields(self)),
                                   protocol=pickle.HIGHEST_PROTOCOL)
            object.__setattr__(self, "_payload", payload)
        return (_received, (payload,))

    def restrict(self, start: int, stop: int) -> tuple[_Setup]:
        """The setup of one chunk: given samples cut to its scenarios."""
        if all(d.samples is None for d in self.dists.values()):
            return (self,)
        if self.system == "mode":
            start, stop = _aligned(start, stop, self.n)
        cut = {k: d.restrict(start, stop) for k, d in self.dists.items()}
        return (_Setup(self.system, self.seed, self.n, cut, self.shaper, self.crane,
                       self.velocity, self.options),)


# the setups this process has unpickled, by their bytes: a worker receives the same one for
# every chunk of a study (a few kept: a study with given samples sends each chunk its own)
_RECEIVED: dict[bytes, _Setup] = {}
_RECEIVED_MAX = 8


def _received(payload: bytes) -> _Setup:
    """The setup pickled as `payload`, unpickled once per process."""
    setup = _RECEIVED.get(payload)
    if setup is None:
        if len(_RECEIVED) >= _RECEIVED_MAX:
            _RECEIVED.clear()
        setup = _RECEIVED[payload] = _Setup(*pickle.loads(payload))
        object.__setattr__(setup, "_payload", payload)
    return setup


def chunk_size(system: str, chunk: int | None, n: int) -> int:
    """Scenarios per chunk of a study of `n` scenarios of `system` ("mode" or "crane").

    `chunk` (None: the default of `system`), at most `n`. A mode's chunks are whole blocks of
    ``draws.BLOCK`` scenarios (its V is evaluated block by block, see :func:`_mode_chunk`): a
    smaller chunk would compute its whole block and keep a slice, so `chunk` is rounded up.
    """
    chunk = check.integer("chunk", DEFAULT_CHUNK[system] if chunk is None else chunk, 1,
                          10_000_000)
    if system == "mode":
        chunk = -(-chunk // draws.BLOCK) * draws.BLOCK
    return min(chunk, n)


def task_size(system: str, chunk: int, n: int, executor: Any = None,
              workers: int | None = None) -> int:
    """Scenarios per task of a study cut into chunks of `chunk`: a multiple of `chunk`.

    A task runs whole chunks, about ``TASKS_PER_WORKER`` tasks per worker of the executor (one
    in this process), at most ``TASK_MOST[system]`` scenarios (but one chunk) and at least
    ``TASK_LEAST[system]``, so that the executor's own cost of a task stays a small part of it
    whatever the chunk. The numbers depend on neither.
    """
    chunks = -(-n // chunk)
    tasks = min(chunks, TASKS_PER_WORKER * worker_count(executor, workers))
    per = min(-(-chunks // tasks), max(1, TASK_MOST[system] // chunk))
    per = max(per, -(-TASK_LEAST[system] // chunk))
    return min(per * chunk, n)


def _parameters(setup: _Setup, start: int, stop: int) -> dict[str, NDArray[np.float64]]:
    return {k: draws.draw(d, setup.seed, k, start, stop) for k, d in setup.dists.items()}


def _mode_chunk(start: int, stop: int, setup: _Setup) -> dict[str, NDArray[np.float64]]:
    """Scenarios ``start .. stop - 1`` of a mode study: one chunk, or a task of many.

    Every parameter is drawn for the whole range first (block by block, each block from its
    own stream), then V is evaluated block by block.
    """
    from inputshaping.sensitivity import residual_vibration

    # V is evaluated on whole blocks of draws.BLOCK scenarios and then cut: the BLAS product
    # inside residual_vibration rounds a lone row differently from a row of a larger array,
    # so the same scenario must always be computed as part of the same array
    lo, hi = _aligned(start, stop, setup.n)
    p = _parameters(setup, lo, hi)
    v = np.empty(hi - lo)
    for a in range(0, hi - lo, draws.BLOCK):
        f = p["frequency"][a:a + draws.BLOCK]
        z = p["damping"][a:a + draws.BLOCK] if "damping" in p else 0.0
        v[a:a + draws.BLOCK] = residual_vibration(setup.shaper, f, z, **setup.options)
    cut = slice(start - lo, stop - lo)
    return {**{k: c[cut] for k, c in p.items()}, "residual_vibration": v[cut]}


def _aligned(start: int, stop: int, n: int) -> tuple[int, int]:
    """The smallest range of whole blocks (the last one may be short) covering a chunk."""
    return start // draws.BLOCK * draws.BLOCK, min(-(-stop // draws.BLOCK) * draws.BLOCK, n)


def _crane_task(start: int, stop: int, setup: _Setup, chunk: int
                ) -> dict[str, NDArray[np.float64]]:
    """Scenarios ``start .. stop - 1`` of a crane study: drawn at once, simulated by chunks."""
    p = _parameters(setup, start, stop)
    parts = [_crane_chunk(a - start, min(a + chunk, stop) - start, setup, p)
             for a in range(start, stop, chunk)]
    return parts[0] if len(parts) == 1 else {k: np.concatenate([q[k] for q in parts])
                                             for k in parts[0]}


def _crane_chunk(start: int, stop: int, setup: _Setup, drawn: dict[str, NDArray[np.float64]]
                 ) -> dict[str, NDArray[np.float64]]:
    """Rows ``start .. stop - 1`` of the parameters `drawn`, simulated in one batch."""
    from inputshaping.crane import Crane2D, simulate_crane_batch

    p = {k: v[start:stop] for k, v in drawn.items()}
    base = setup.crane
    drawn = [k for k in _CRANE_FIELDS if k in p]
    cranes: Any = base
    if drawn:
        # simulate_crane_batch takes Crane2D objects; one per scenario when a field varies
        cols = [p[k] if k in p else np.full(stop - start, getattr(base, k))
                for k in _CRANE_FIELDS]
        cranes = [Crane2D(*row) for row in np.column_stack(cols).tolist()]
    swing = np.column_stack([p.get("initial_swing_x", np.zeros(stop - start)),
                             p.get("initial_swing_y", np.zeros(stop - start))])
    r = simulate_crane_batch(cranes, np.broadcast_to(setup.velocity, (stop - start,
                                                                     setup.velocity.size)),
                             initial_swing=swing, **setup.options)
    m = r.metrics
    out = {k: m[k] for k in CRANE_QUANTITIES if k in m}
    out["residual_swing"] = np.maximum(m["residual_swing_x"], m["residual_swing_y"])
    out["max_swing"] = np.maximum(m["max_swing_x"], m["max_swing_y"])
    return {**p, **{k: out[k] for k in CRANE_QUANTITIES}}


@dataclass(frozen=True, eq=False, repr=False)
class MonteCarlo:
    """The outcome of :func:`monte_carlo`: one row per scenario.

    Attributes
    ----------
    table : dict of numpy.ndarray
        Name -> ``(n,)`` array: the drawn parameters, then the quantities.
    parameters : tuple of str
        The names of the drawn (or given) parameters in `table`.
    quantities : tuple of str
        The names of the computed quantities in `table` (``residual_vibration`` for a mode;
        ``residual_swing``, ``max_swing`` (rad, the larger axis), per-axis swings,
        ``settle_time``, ``finish_time`` (s, inf if never settled), ``payload_overshoot`` (m)
        for a crane).
    system : {"mode", "crane"}
        What was simulated.
    n : int
        Number of scenarios.
    seed : int
        The seed (the entropy drawn when ``seed=None`` was given): passing it again repeats
        the study.
    chunk : int
        Scenarios per chunk of the run (the numbers do not depend on it).
    plant : dict
        The distributions as JSON-ready data.
    _setup : object
        What a chunk needs (the shaper or command, the crane, the options): :meth:`rerun`
        uses it.
    """

    table: dict[str, NDArray[np.float64]]
    parameters: tuple[str, ...]
    quantities: tuple[str, ...]
    system: str
    n: int
    seed: int
    chunk: int
    plant: dict[str, Any]
    _setup: _Setup

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return (f"MonteCarlo({self.n} {self.system} scenarios, parameters "
                f"{list(self.parameters)}, seed={self.seed})")

    def _index(self, index: int) -> int:
        return check.integer("index", index, -self.n, self.n - 1) % self.n

    def _column(self, name: str) -> NDArray[np.float64]:
        if name not in self.table:
            raise check.ParameterError(f"name must be one of {', '.join(self.table)}, got "
                                       f"{name!r}")
        return self.table[name]

    def percentile(self, name: str, q: ArrayLike, *, method: str = "linear") -> Any:
        """Percentiles of one column (:func:`numpy.percentile`).

        Parameters
        ----------
        name : str
            A key of `table`.
        q : float or array_like
            Percentages in [0, 100].
        method : str, optional
            numpy's interpolation method. With ``"linear"``, an interpolation that reaches a
            scenario at +inf (never settled) is +inf.

        Returns
        -------
        float or numpy.ndarray
            One value per `q`.
        """
        qs = check.finite_array("q", q)
        if np.any((qs < 0) | (qs > 100)):
            raise check.ParameterError("q must lie in [0, 100]")
        col = self._column(name)
        with np.errstate(invalid="ignore"):
            out = np.percentile(col, qs, method=method)
        if method == "linear" and np.isposinf(col).any():
            # numpy's interpolation next to +inf (a scenario that never settled) gives
            # inf - inf = NaN; the value is the lower neighbour at weight 0, else +inf
            rank = qs / 100.0 * (col.size - 1)
            lower = np.percentile(col, qs, method="lower")
            out = np.where(np.isnan(out) & ~np.isnan(lower),
                           np.where(rank == np.floor(rank), lower, np.inf), out)
        return float(out) if np.ndim(out) == 0 else out

    def percentile_interval(self, name: str, q: float, confidence: float = 0.95
                            ) -> tuple[float, float]:
        """A distribution-free confidence interval for the `q`-th percentile of `name`.

        The interval between two order statistics: with ``B ~ Binomial(n, q / 100)`` the number
        of scenarios below the true percentile, ranks ``l = ppf((1 - c) / 2)`` and
        ``u = ppf((1 + c) / 2) + 1`` of B give ``P(x_(l) <= true <= x_(u)) >= c`` for any
        continuous distribution (exact binomial, no normal approximation). It says how far
        the sampled percentile may be from the plant's, not how well the model fits.

        Parameters
        ----------
        name : str
            A key of `table`.
        q : float
            Percentage in (0, 100).
        confidence : float, optional
            Coverage probability in (0, 1).

        Returns
        -------
        tuple of float
            ``(low, high)``; ``-inf`` or ``+inf`` where `n` is too small for the confidence.
        """
        from scipy.stats import binom

        col = np.sort(self._column(name))
        p = check.fraction("q / 100", check.finite("q", q) / 100.0)
        c = check.fraction("confidence", confidence)
        lo = int(binom.ppf((1.0 - c) / 2.0, col.size, p))
        hi = int(binom.ppf((1.0 + c) / 2.0, col.size, p)) + 1
        # ranks are 1-based: rank 0 or n + 1 means no order statistic is far enough out
        return (float(col[lo - 1]) if lo >= 1 else -math.inf,
                float(col[hi - 1]) if hi <= col.size else math.inf)

    def worst(self, name: str, k: int = 10) -> NDArray[np.int64]:
        """Indices of the `k` scenarios with the largest `name`, largest first.

        Parameters
        ----------
        name : str
            A key of `table`.
        k : int, optional
            How many, >= 1 (at most `n`).

        Returns
        -------
        numpy.ndarray
            Scenario indices (ties: the lower index first); :meth:`rerun` repeats one.
        """
        col = self._column(name)
        k = check.integer("k", k, 1, self.n)
        return np.argsort(-col, kind="stable")[:k]

    def scenario(self, index: int) -> dict[str, float]:
        """The parameters of scenario `index`.

        Parameters
        ----------
        index : int
            In ``-n .. n - 1``.

        Returns
        -------
        dict of float
            Parameter name -> value.
        """
        i = self._index(index)
        return {k: float(self.table[k][i]) for k in self.parameters}

    def rerun(self, index: int) -> Any:
        """Repeat scenario `index` alone, with the same numbers as in the table.

        Parameters
        ----------
        index : int
            A scenario, as in :meth:`scenario`.

        Returns
        -------
        float or CraneResponse
            The residual vibration of a mode, or the crane's full response (time series and
            metrics) to plot or inspect.
        """
        i = self._index(index)
        setup = self._setup.restrict(i, i + 1)[0]
        if self.system == "mode":
            return float(_mode_chunk(i, i + 1, setup)["residual_vibration"][0])
        from inputshaping.crane import Crane2D, simulate_crane_batch

        p = self.scenario(i)
        crane = Crane2D(*(p.get(k, getattr(setup.crane, k)) for k in _CRANE_FIELDS))
        swing = (p.get("initial_swing_x", 0.0), p.get("initial_swing_y", 0.0))
        assert setup.velocity is not None
        return simulate_crane_batch(crane, setup.velocity[None], initial_swing=swing,
                                    **setup.options).response(0)

    def plot(self, ax: Any = None, name: str | None = None, **kwargs: Any) -> Any:
        """Plot the empirical distribution (CDF) of one quantity.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw.
        name : str, optional
            A key of `table` (default the first quantity).
        **kwargs
            Passed to ``ax.plot``.

        Returns
        -------
        list of matplotlib.lines.Line2D
        """
        from inputshaping.study.figures import cdf

        name = name or self.quantities[0]
        kwargs.setdefault("label", name)
        # every quantity and parameter not listed is an angle
        return cdf(self._column(name), ax=ax, xlabel=name + _UNITS.get(name, " [rad]"),
                   **kwargs)


def monte_carlo(shaper_or_move: Any, *, plant: dict[str, Any], n: int, seed: int | None = None,
                crane: Any = None, fs: float = 100.0, executor: Any = None,
                workers: int | None = None, chunk: int | None = None,
                progress: Any = None, **options: Any) -> MonteCarlo:
    """Simulate a shaper (or a shaped move) over `n` plants drawn from distributions.

    Two systems: a vibration mode (give a shaper and ``plant`` keys ``frequency`` and
    optionally ``damping``; V is :func:`~inputshaping.residual_vibration` over the drawn
    arrays, vectorized) or an overhead crane (give a velocity command, or a
    :class:`~inputshaping.ShapedMove`, and ``crane=Crane2D(...)``; plant keys among
    ``rope_length``, ``payload_mass``, ``trolley_mass_x``, ``trolley_mass_y``, ``gravity``,
    ``initial_swing_x``, ``initial_swing_y`` in rad; each chunk runs
    :func:`~inputshaping.simulate_crane_batch` on the X axis).

    Parameters
    ----------
    shaper_or_move : Shaper, DigitalShaper, SosShaper, ShapedMove or array_like
        The shaper (mode) or the X velocity command in m/s sampled at `fs` (crane).
    plant : dict
        Parameter name -> distribution: ``("uniform", low, high)``, ``("normal", mean, std)``,
        ``("normal", mean, std, low, high)`` (truncated to the bounds), a number (fixed), or
        `n` given samples (scenario ``i`` takes sample ``i``). Every value drawn must lie in the
        parameter's range (a normal needs bounds where the range is bounded).
    n : int
        Number of scenarios, 1 .. 2e7.
    seed : int, optional
        Seed, >= 0; default fresh entropy (recorded in the result).
    crane : Crane2D, optional
        The crane whose fields are not drawn; giving it selects the crane system.
    fs : float, optional
        Sampling rate of the command in Hz (crane).
    executor : Executor or distributed.Client, optional
        Where the chunks run (see :func:`~inputshaping.parallel.map_chunks`); default here.
    workers : int, optional
        Run on a local process pool of this many processes instead.
    chunk : int, optional
        Scenarios per chunk (default 65536 for a mode, 512 for a crane): a crane's chunk is
        simulated in one batch (its states are in memory together); a mode's is rounded up to
        whole blocks of 4096 scenarios, on which its V is evaluated. Each task sent to the
        executor runs several whole chunks (:func:`task_size`: about four tasks per worker, a
        mode's of 131072 to 1048576 scenarios, a crane's of at most 8192). The numbers depend
        on neither.
    progress : callable, optional
        ``progress(done, total)`` in chunks, after each completed task.
    **options
        For a mode: ``definition`` of :func:`~inputshaping.residual_vibration`. For a crane:
        ``model``, ``drive``, ``settle_tolerance``, ``substeps``, ``duration``, ``kp``, ``kd``,
        ``servo_frequency``, ``servo_damping`` of :func:`~inputshaping.simulate_crane_batch`.

    Returns
    -------
    MonteCarlo
        The table of parameters and quantities, with percentiles and the worst scenarios.

    Notes
    -----
    Same seed, same numbers, bit for bit, whatever the executor and the chunk size: scenario
    ``i``'s parameters come from a random stream of its block of 4096 scenarios, seeded by
    ``SeedSequence(seed, spawn_key=(i // 4096, crc32(parameter)))``, and every chunk draws the
    blocks it overlaps (``inputshaping.study.draws``). For the crane, the time grid and the RK4
    step are fixed from the whole plant range (the longest rope sets the duration, the shortest
    the substeps), not per chunk, so a scenario is integrated the same way in every chunk.

    Examples
    --------
    >>> import inputshaping as ish
    >>> mc = ish.monte_carlo(ish.zvd(4.0, 0.03), plant={"frequency": ("uniform", 3.0, 5.0),
    ...                      "damping": ("uniform", 0.01, 0.05)}, n=10_000, seed=1)
    >>> bool(mc.percentile("residual_vibration", 95) < 0.3)
    True
    """
    n = check.integer("n", n, 1, MAX_SCENARIOS)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    seed = check.integer("seed", seed, 0)
    if not isinstance(plant, dict) or not plant:
        raise check.ParameterError("plant must be a non-empty dict of parameter -> "
                                   "distribution")
    system = "mode" if crane is None else "crane"
    allowed = MODE_PARAMETERS if system == "mode" else CRANE_PARAMETERS
    unknown = sorted(set(plant) - set(allowed))
    if unknown:
        raise check.ParameterError(f"plant: unknown parameter(s) {', '.join(unknown)} for a "
                                   f"{system}; allowed: {', '.join(allowed)}")
    dists = {k: draws.parse(k, plant[k], n, allowed[k]) for k in plant}
    if system == "mode":
        setup = _mode_setup(shaper_or_move, dists, seed, n, options)
    else:
        setup = _crane_setup(shaper_or_move, crane, _Setup("crane", seed, n, dists), fs,
                             options)
    chunk = chunk_size(system, chunk, n)
    if system == "crane":
        # one chunk holds (chunk, 8, samples) float64 states: bound it before any worker runs
        samples = math.floor(setup.options["duration"] * fs + 1e-9) + 1
        check.sample_count(chunk * 8 * samples, f"one chunk ({chunk} scenarios) of the study")
    # each task runs whole chunks; progress counts the chunks
    task = task_size(system, chunk, n, executor, workers)
    if system == "mode":
        fn, args = _mode_chunk, setup.restrict
    else:
        def args(a: int, b: int) -> tuple[Any, ...]:
            return (*setup.restrict(a, b), chunk)
        fn = _crane_task
    parts = map_chunks(fn, n, chunk=task, args=args, executor=executor, workers=workers,
                       progress=progress, count=lambda a, b: -(-(b - a) // chunk))
    table = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    names = tuple(dists)
    return MonteCarlo(table, names, tuple(k for k in table if k not in dists), system, n,
                      seed, chunk, {k: d.describe() for k, d in dists.items()}, setup)


def _mode_setup(shaper: Any, dists: dict[str, draws.Distribution], seed: int, n: int,
                options: dict[str, Any]) -> _Setup:
    if "frequency" not in dists:
        raise check.ParameterError("plant needs 'frequency' for a vibration mode (or give "
                                   "crane= for a crane)")
    if not callable(getattr(shaper, "vibration", None)):  # any kind: it answers V of a mode
        raise check.ParameterError(f"shaper_or_move must be a shaper for a vibration mode, got "
                                   f"{type(shaper).__name__}")
    extra = sorted(set(options) - set(MODE_OPTIONS))
    if extra:
        raise TypeError(f"unrecognized keyword(s): {', '.join(extra)}")
    return _Setup("mode", seed, n, dists, shaper=shaper, options=dict(options))


#: the options (keywords) :func:`monte_carlo` takes for a vibration mode and for a crane
MODE_OPTIONS = ("definition",)
CRANE_OPTIONS = ("model", "drive", "settle_tolerance", "substeps", "duration", "kp", "kd",
                 "servo_frequency", "servo_damping")


def _crane_setup(move: Any, crane: Any, base: _Setup, fs: float, options: dict[str, Any]
                 ) -> _Setup:
    from inputshaping.crane import Crane2D, rk4_substeps, swing_tail

    if not isinstance(crane, Crane2D):
        raise check.ParameterError(f"crane must be a Crane2D, got {type(crane).__name__}")
    extra = sorted(set(options) - set(CRANE_OPTIONS))
    if extra:
        raise TypeError(f"unrecognized keyword(s): {', '.join(extra)}")
    fs = check.positive("fs", fs)
    dists = base.dists
    velocity = getattr(move, "velocity", move)
    velocity = check.finite_array("shaper_or_move", velocity, ndim=1)
    if velocity.size < 2:
        raise check.ParameterError("shaper_or_move must be a velocity command of >= 2 samples "
                                   "(or a ShapedMove) for a crane")
    check.sample_count(velocity.size, "the command")

    def span(name: str) -> tuple[float, float]:
        d = dists.get(name)
        v = getattr(crane, name)
        return (v, v) if d is None else (d.low, d.high)

    (l_lo, l_hi), (g_lo, g_hi) = span("rope_length"), span("gravity")
    opts = dict(options)
    if opts.get("duration") is None:
        # the default of simulate_crane_batch, from the longest rope of the whole study
        opts["duration"] = (velocity.size + math.ceil(swing_tail(l_hi, g_lo) * fs)) / fs
    if opts.get("substeps") is None:
        # simulate_crane_batch's rule (rk4_substeps) over the whole plant range,
        # not per chunk: the shortest rope, or the servo's fastest root for drive="force"
        w_fast = math.sqrt(g_hi / l_lo)
        if opts.get("drive") == "force":
            if opts.get("kp") is not None or opts.get("kd") is not None:
                raise check.ParameterError("give substeps= with drive='force' and kp or kd")
            from inputshaping.crane.inputs import servo_gains, servo_root

            # the default gains scale with the masses: the root is the same for every plant
            masses = crane.drive_masses
            w_fast = max(w_fast, servo_root(masses, *servo_gains(
                masses, None, None, opts.get("servo_frequency", 5.0),
                opts.get("servo_damping", 1.0))))
        opts["substeps"] = rk4_substeps(w_fast, fs)
    opts["fs"] = fs
    return _Setup("crane", base.seed, base.n, dists, crane=crane, velocity=velocity, options=opts)
