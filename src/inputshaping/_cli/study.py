"""The ``study`` verb: a Monte Carlo study from a JSON file, in process or on Dask."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from inputshaping import _validation as check
from inputshaping._cli.output import Output, add_json, add_output, dumps, written

EXAMPLE = "inputshaping study study.json -o study"


def study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="study file (JSON: plant ranges, shapers, moves, n)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on this Dask scheduler (tcp://host:8786)")
    where.add_argument("--workers", type=int, metavar="N",
                       help="run on a local pool of N processes (default: this process)")
    p.add_argument("--progress", action="store_true",
                   help="show the progress bar on stderr even when it is not a terminal")
    add_json(p, "the percentiles of each case")
    add_output(p, Output("folder", {}), "output folder for results.parquet, summary.json and "
               "the figure (without it only the percentiles are printed)")
    p.set_defaults(func=_cmd_study)


def _cmd_study(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from inputshaping.study import spec

    study = spec.read(args.spec)
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise check.ParameterError(
                "--scheduler needs Dask: pip install 'inputshaping[dask]'") from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise check.ParameterError(
                f"--scheduler {args.scheduler}: cannot connect ({exc})") from None
    bars: list[Any] = []  # made at the first completed chunk: a refused study prints no bar

    def progress(done: int, total: int) -> None:
        if not bars:
            # on a terminal only unless asked (disable=None): a log gets the result lines alone
            bars.append(tqdm(total=total, unit="chunk", desc="study", file=sys.stderr,
                             mininterval=0.5, disable=False if args.progress else None))
        bars[0].update(done - bars[0].n)

    summary: dict[str, Any] = {}

    def run() -> None:
        summary.update(spec.run(study, args.out, executor=client, workers=args.workers,
                                progress=progress))

    try:
        if args.out is None:
            run()
        else:
            written(args, run)
    finally:
        for bar in bars:
            bar.close()
        if client is not None:
            client.close()
    if args.json:
        print(dumps(summary))
    else:
        q = study.main_quantity
        for case, table in summary.items():
            p = table[q]
            print(f"{case}: {q} median {p['50.0']:.4g}, 95 % {p['95.0']:.4g}, "
                  f"max {p['100.0']:.4g}")
    return 0
