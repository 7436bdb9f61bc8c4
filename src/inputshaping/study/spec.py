"""The study file of ``inputshaping study``: every shaper (x every move) over one drawn plant.

A study file is JSON::

    {"n": 100000, "seed": 1,
     "plant": {"rope_length": ["uniform", 0.4, 1.0]},
     "crane": {"payload_mass": 1.5},
     "fs": 100,
     "shapers": [{"name": "zv", "design": "zv", "frequency": 0.557},
                 {"name": "none", "design": "none"},
                 {"name": "mine", "file": "shaper.json"}],
     "moves": [{"name": "1 m", "distance": 1.0, "max_velocity": 0.4,
                "max_acceleration": 0.5}]}

With ``moves`` (or ``crane``) it is a crane study, otherwise a vibration-mode study (``plant``
keys ``frequency`` and ``damping``, no moves). Optional keys: ``chunk``, ``options`` (the
options of :func:`~inputshaping.monte_carlo` for the study's system: ``definition`` for a
mode; ``model``, ``drive``, ``settle_tolerance``, ... for a crane; the other keys of the file
are not options). Numbers are JSON numbers: ``"5"`` (a string) is refused. Every case uses
the same seed, so the cases are compared on the same plants (common random numbers).
``design`` is any registry design (:data:`inputshaping.designs.DESIGNS`: zv, mzv, zvd, zvdd,
ei, cv, robust, cheby2, iir, iir_box), given the context fields it reads (``frequency``,
``damping``, ``frequency_range``, ``damping_range``, ``vtol``) and its parameters by name
(``humps``, ``fs``, band edges in Hz, ...), or none; ``file`` is a shaper JSON file, relative
to the study file. The output folder receives ``results.parquet`` (one row per case and
scenario; the spec and the package version in its metadata), ``summary.json`` (percentiles
per case) and one CDF figure per main quantity.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from inputshaping import _validation as check

_KEYS = {"n", "seed", "chunk", "plant", "crane", "fs", "shapers", "moves", "options"}
_MOVE_KEYS = {"name", "distance", "max_velocity", "max_acceleration"}
# a study's shaper names any registry design (inputshaping.designs.DESIGNS), or "none"
_NONE = "none"
PERCENTILES = (50.0, 90.0, 95.0, 99.0, 100.0)
PARQUET_HINT = "writing the Parquet table needs pyarrow: pip install 'inputshaping[parquet]'"


@dataclass(frozen=True)
class Case:
    """One shaper (and move) of a study, ready for :func:`~inputshaping.monte_carlo`."""

    shaper: str
    move: str
    subject: Any  # the shaper (mode) or the shaped velocity command (crane)


@dataclass(frozen=True)
class Study:
    """A checked study file."""

    spec: dict[str, Any]
    cases: tuple[Case, ...]
    kwargs: dict[str, Any]  # the keywords of monte_carlo shared by every case

    @property
    def main_quantity(self) -> str:
        """The quantity the figures show."""
        return "residual_swing" if "crane" in self.kwargs else "residual_vibration"


def read(path: str | os.PathLike[str]) -> Study:
    """Read and check a study file; every problem is a ParameterError naming the key."""
    from inputshaping.schema import read_json

    p = Path(path)
    spec = read_json(p)  # bounded, one-line errors naming the file
    if not isinstance(spec, dict):
        raise check.ParameterError(f"{p}: a study file holds a JSON object")
    unknown = sorted(set(spec) - _KEYS)
    if unknown:
        raise check.ParameterError(f"{p}: unknown key(s) {', '.join(unknown)}; allowed: "
                                   f"{', '.join(sorted(_KEYS))}")
    for key in ("n", "plant", "shapers"):
        if key not in spec:
            raise check.ParameterError(f"{p}: the key {key!r} is missing")
    _no_numbers_as_strings(spec, p)
    crane_study = "moves" in spec or "crane" in spec
    fs = check.positive("fs", spec.get("fs", 100.0))
    options = _options(spec.get("options", {}), crane_study)
    kwargs: dict[str, Any] = {"plant": spec["plant"], "n": spec["n"],
                              "seed": spec.get("seed", 0), "chunk": spec.get("chunk"),
                              **options}
    shapers = _shapers(spec["shapers"], p.parent, fs if crane_study else None)
    if not crane_study:
        cases = tuple(Case(name, "", s) for name, s in shapers)
    else:
        from inputshaping.crane import Crane2D

        fields = spec.get("crane", {})
        if not isinstance(fields, dict):
            raise check.ParameterError("crane must be a JSON object of Crane2D fields")
        try:
            kwargs["crane"] = Crane2D(**fields)
        except TypeError:
            raise check.ParameterError(f"crane: unknown field(s) in {sorted(fields)}") from None
        kwargs["fs"] = fs
        cases = tuple(Case(sname, mname, _shaped(v, s, fs))
                      for mname, v in _moves(spec.get("moves"), fs) for sname, s in shapers)
    return Study(spec, cases, kwargs)


def _no_numbers_as_strings(value: Any, p: Path, where: str = "") -> None:
    """Refuse a number written as a string anywhere but in a name or a file name."""
    if isinstance(value, dict):
        for k, v in value.items():
            if k not in {"name", "file"}:
                _no_numbers_as_strings(v, p, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _no_numbers_as_strings(v, p, f"{where}[{i}]")
    elif isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return
        raise check.ParameterError(f"{p}: {where} is the string {value!r}; write a number "
                                   "without quotes")


def _options(options: Any, crane_study: bool) -> dict[str, Any]:
    """The ``options`` of a study file, checked against the system's options."""
    from inputshaping.study.montecarlo import CRANE_OPTIONS, MODE_OPTIONS

    if not isinstance(options, dict):
        raise check.ParameterError("options must be a JSON object")
    allowed = CRANE_OPTIONS if crane_study else MODE_OPTIONS
    for key in options:
        if key in _KEYS:
            raise check.ParameterError(f"options: {key!r} is a key of the study file, not an "
                                       f"option (give it at the top level)")
        if key not in allowed:
            system = "crane" if crane_study else "vibration-mode"
            raise check.ParameterError(f"options: unknown option {key!r} for a {system} "
                                       f"study; allowed: {', '.join(allowed)}")
    return options


def _named_list(value: Any, what: str) -> list[dict[str, Any]]:
    if not isinstance(value, list) or not value or not all(isinstance(e, dict) for e in value):
        raise check.ParameterError(f"{what} must be a non-empty list of JSON objects")
    names = [str(e.get("name", "")) for e in value]
    if "" in names or len(set(names)) != len(names):
        raise check.ParameterError(f"every entry of {what} needs a distinct 'name', got {names}")
    return value


def _shapers(value: Any, folder: Path, fs: float | None) -> list[tuple[str, Any]]:
    from inputshaping import schema
    from inputshaping.designs import names
    from inputshaping.shaper import Shaper

    out = []
    for e in _named_list(value, "shapers"):
        name = e["name"]
        if "file" in e:
            out.append((name, schema.load(folder / str(e["file"]))))
            continue
        design = check.choice(f"shapers[{name!r}].design", e.get("design"), (*names(), _NONE))
        if design == _NONE:
            out.append((name, None if fs is not None else Shaper([1.0], [0.0], name="none")))
            continue
        out.append((name, _designed(name, design, {k: v for k, v in e.items()
                                                   if k not in {"name", "design"}})))
    return out


def _designed(name: str, design: str, args: dict[str, Any]) -> Any:
    """A registry design from a study entry: its context fields and parameters by name."""
    from inputshaping.designs import DESIGNS, Context, params

    d = DESIGNS[design]
    own = {p.name for p in d.params}
    allowed = set(d.uses) | own
    needed = {u for u in d.uses if u in {"frequency", "frequency_range"}}
    if set(args) - allowed or needed - set(args):
        raise check.ParameterError(
            f"shapers[{name!r}]: a {design} design takes {', '.join(sorted(allowed))} "
            f"({' and '.join(sorted(needed))} required)")
    # a context field the design reads but the entry leaves out: undamped, tolerance 0.05
    defaults = {"damping": 0.0, "damping_range": (0.0, 0.0), "vtol": 0.05}
    ctx = {u: args.get(u, defaults.get(u)) for u in d.uses}
    ctx = {k: tuple(v) if k.endswith("_range") else v for k, v in ctx.items()}
    context = Context(**ctx)
    with_params = {k: v for k, v in args.items() if k in own}
    # "vtol" is a parameter of some designs (ei, cv) and a context field of others
    return d.build(context, params(d, with_params, context.frequency))


def _moves(value: Any, fs: float) -> list[tuple[str, Any]]:
    from inputshaping.commands import trapezoidal_velocity

    out = []
    for e in _named_list(value, "moves"):
        if set(e) != _MOVE_KEYS:
            raise check.ParameterError(f"moves[{e['name']!r}] needs exactly the keys "
                                       f"{', '.join(sorted(_MOVE_KEYS))}")
        out.append((e["name"], trapezoidal_velocity(e["distance"], e["max_velocity"],
                                                    e["max_acceleration"], fs)))
    return out


def _shaped(velocity: Any, shaper: Any, fs: float) -> Any:
    from inputshaping.commands import shape_velocity

    return velocity if shaper is None else shape_velocity(velocity, shaper, fs).velocity


def run(study: Study, out: str | os.PathLike[str] | None, *, executor: Any = None,
        workers: int | None = None, progress: Callable[[int, int], None] | None = None
        ) -> dict[str, Any]:
    """Run every case and write the output folder; nothing is left behind on any error.

    The files are written into a temporary folder beside `out` and moved into `out` (made if
    needed) only when all are complete: an interrupted study leaves neither `out` nor any
    partial file. With `out` None nothing is written (the summary only).
    """
    from inputshaping import plot
    from inputshaping._files import output_folder, output_folder_path
    from inputshaping.study.montecarlo import chunk_size, monte_carlo

    target = None if out is None else output_folder_path(out)
    if target is not None:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise check.ParameterError(PARQUET_HINT) from None
    results = []
    # the chunks of all cases in one count, for one progress bar
    n = check.integer("n", study.kwargs["n"], 1)
    system = "crane" if "crane" in study.kwargs else "mode"
    per_case = math.ceil(n / chunk_size(system, study.kwargs["chunk"], n))
    if progress is not None:  # at once: a bar from the start, not after the first chunk
        progress(0, per_case * len(study.cases))
    for k, case in enumerate(study.cases):
        def step(done: int, _total: int, k: int = k) -> None:
            if progress is not None:
                progress(k * per_case + done, per_case * len(study.cases))

        results.append(monte_carlo(case.subject, executor=executor, workers=workers,
                                   progress=step, **study.kwargs))
    summary = {f"{c.shaper}|{c.move}" if c.move else c.shaper: {
        q: dict(zip(map(str, PERCENTILES), r.percentile(q, PERCENTILES).tolist(), strict=True))
        for q in r.quantities} for c, r in zip(study.cases, results, strict=True)}
    if target is None:
        return summary
    with output_folder(target) as tmp:  # the files appear in `out` only when all are complete
        _write_parquet(tmp / "results.parquet", study, results)
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n",
                                          encoding="utf-8")
        q = study.main_quantity

        def draw(ax: Any) -> None:
            for c, r in zip(study.cases, results, strict=True):
                r.plot(ax=ax, name=q, label=f"{c.shaper} {c.move}".strip())

        plot.save_figure(draw, tmp / f"{q}_cdf.png", legend=True)
    return summary


def _write_parquet(path: Path, study: Study, results: list[Any]) -> None:
    from importlib.metadata import version

    import pyarrow as pa
    import pyarrow.parquet as pq

    cols: dict[str, Any] = {"shaper": [], "move": [], "scenario": []}
    for c, r in zip(study.cases, results, strict=True):
        cols["shaper"].append(np.full(r.n, c.shaper, dtype=object))
        cols["move"].append(np.full(r.n, c.move, dtype=object))
        cols["scenario"].append(np.arange(r.n))
        for k, v in r.table.items():
            cols.setdefault(k, []).append(v)
    table = pa.table({k: pa.array(np.concatenate(v)) for k, v in cols.items()})
    meta = {"inputshaping.spec": json.dumps(study.spec),
            "inputshaping.version": version("inputshaping"),
            "inputshaping.seed": str(results[0].seed)}
    pq.write_table(table.replace_schema_metadata(meta), path)
