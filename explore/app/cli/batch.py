"""``explore batch``: a sweep on local processes or Ray, its table, summary and plots."""
from __future__ import annotations

import argparse
from pathlib import Path

from explore.app.cli.checks import _check_at_least, _writable_folder
from explore.app.cli.output import _announce_compile, _print_json
from explore.errors import ConfigError


def _cmd_batch(args: argparse.Namespace) -> int:
    # deferred: heavy (rich, the batch executor) on explore --help, loaded only for this command
    from explore.app.batch.aggregate import summary_text

    # deferred: heavy (planner, simulator), loaded only for this command
    from explore.app.batch.sweep import check_outputs, load_sweep, run_sweep

    out = Path(args.out) if args.out else None
    plots = []
    for spec in args.plot or []:
        metric, sep, axis = spec.partition(":")
        if not sep or not metric or not axis:
            raise ConfigError(f"--plot {spec!r}: expected METRIC:AXIS")
        plots.append((metric, axis))
    _check_at_least(args.workers, 1, "--workers")
    if out is not None:
        _writable_folder(out, "--out")
    sweep = load_sweep(args.sweep, out_dir=out)
    if out is None:
        out = Path("results") / "batch" / sweep.name
        _writable_folder(out, "--out (default)")
    if sweep.file.skill is not None and not args.out:
        sweep = load_sweep(args.sweep, out_dir=out)  # its one-leaf plan next to the results
    check_outputs(sweep, plots, args.format)  # bad input before the notice: one line on stderr
    if not args.quiet:
        _announce_compile()
    outcome = run_sweep(sweep, out, workers=args.workers, ray_address=args.ray,
                        progress=not (args.quiet or args.json), table_format=args.format, plots=plots)
    if args.json:
        _print_json({"summary": outcome.summary, "written": {
            "table": outcome.table, "summary": outcome.summary_path, "plots": outcome.plots}})
    else:
        print(summary_text(outcome.summary))
        print(f"written     {outcome.table}, {outcome.summary_path}"
              + "".join(f", {p}" for p in outcome.plots))
    return 1 if outcome.failed else 0
