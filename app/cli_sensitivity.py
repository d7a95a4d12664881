"""``mountopt sensitivity`` and ``mountopt what-if``: which tolerance makes a design's metrics
scatter, and what a tighter one buys (docs/sensitivity.md).

``register(subparsers)`` adds both commands to the ``mountopt`` parser (app/cli.py calls it).
Bad input exits with code 2 and one line per error, ``mountopt: --flag: reason``; never a
traceback.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

from .cli_common import CliError, in_file, non_negative_int, output_dir, positive_int, read_json_input

PRINTED_LEVELS = ("group", "tolerance", "parameter")
# The solver's defaults (solver/sensitivity.py, solver/what_if.py; tests/test_sensitivity.py
# checks they agree), here so that building the parser imports no physics.
SENSITIVITY_SAMPLES = 1024
SENSITIVITY_RESAMPLES = 200
WHAT_IF_SAMPLES = 1024
WHAT_IF_RESAMPLES = 1000
WHAT_IF_MAX_SAMPLES = 100_000


# -- argument types ----------------------------------------------------------------------------
def design_choice(text: str) -> str | int:
    """argparse type of --design: ``nominal`` or a design number k ≥ 0 of --run's pareto.json."""
    if text == "nominal":
        return text
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is neither 'nominal' nor a design number of the run's pareto.json (0, 1, ...)"
        ) from None
    if k < 0:
        raise argparse.ArgumentTypeError(f"{k} must be 'nominal' or a design number >= 0")
    return k


def scale_item(text: str) -> tuple[str, float]:
    """argparse type of --scale: ``PATTERN=SCALE``, SCALE a number ≥ 0 (0 switches it off)."""
    pattern, sep, value = text.partition("=")
    pattern = pattern.strip()
    if not sep or not pattern:
        raise argparse.ArgumentTypeError(f"{text!r} is not PATTERN=SCALE (e.g. 'mounts.LHM.k0=0.5')")
    try:
        scale = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: the scale {value.strip()!r} is not a number") from None
    if not math.isfinite(scale) or scale < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the scale must be a finite number >= 0 (got {value.strip()})")
    return pattern, scale


def _at_least(minimum: int):
    def check(text: str) -> int:
        value = positive_int(text)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be at least {minimum}")
        return value

    return check


# -- the study and the design ------------------------------------------------------------------
def load_study(path: str):
    from solver.study import StudyFileError, load_study_file

    try:
        return load_study_file(path)
    except StudyFileError as exc:
        raise CliError(in_file(path, exc.errors)) from None


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:  # a JSON text too long to be a file name
        return False


def _design_values(text: str) -> tuple[dict, str | None]:
    """--design-values: a JSON object of design-variable values, @FILE, or a FILE name; an
    entry of pareto.json (with its ``x``) is taken as its ``x``."""
    path = Path(text[1:] if text.startswith("@") else text)
    source = None
    if text.startswith("@") or (not text.lstrip().startswith("{") and _is_file(path)):
        try:
            data = read_json_input(str(path))
        except CliError as exc:
            raise CliError([f"--design-values: {line}" for line in exc.lines]) from None
        source = str(path)
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CliError(
                [f"--design-values: neither a file nor JSON ({exc.msg}, column {exc.colno}): {text[:60]!r}"]
            ) from None
        except RecursionError:
            raise CliError(["--design-values: invalid JSON: nested too deeply"]) from None
    if isinstance(data, dict) and isinstance(data.get("x"), dict):
        data = data["x"]
    if not isinstance(data, dict):
        raise CliError(["--design-values: must be a JSON object of design-variable values ({path: number})"])
    return data, source


def resolve_design(study, args: argparse.Namespace):  # noqa: ANN001 - a solver.study.Study
    """(x or None for the nominal design, the design's description for the output files)."""
    from solver.sensitivity import DesignError, design_from_values, pareto_design

    if args.design_values is not None:
        if args.design != "nominal":
            raise CliError(["--design-values: give either --design K (with --run) or --design-values, not both"])
        values, source = _design_values(args.design_values)
        try:
            return design_from_values(study, values), {"source": "values", "file": source}
        except DesignError as exc:
            raise CliError([f"--design-values: {line}" for line in exc.errors]) from None
    if args.design == "nominal":
        if args.run is not None:
            raise CliError(["--run: give --design K to pick design K of the run's front"])
        return None, {"source": "nominal"}
    if args.run is None:
        raise CliError([f"--design: design {args.design} needs --run DIR (a `mountopt study run` directory)"])
    run = Path(args.run)
    pareto_path = run / "pareto.json" if run.is_dir() else run
    if not _is_file(pareto_path):
        raise CliError([f"--run: no pareto.json in {args.run} (the --out directory of `mountopt study run`)"])
    try:
        pareto = read_json_input(str(pareto_path))
    except CliError as exc:
        raise CliError([f"--run: {line}" for line in exc.lines]) from None
    try:
        x = pareto_design(study, pareto, args.design)
    except DesignError as exc:
        raise CliError([f"--run: {pareto_path}: {line}" for line in exc.errors]) from None
    return x, {"source": "pareto", "run": str(pareto_path), "k": args.design}


def _describe(source: dict[str, Any]) -> str:
    if source["source"] == "pareto":
        return f"design {source['k']} of {source['run']}"
    if source["source"] == "values":
        return f"the design of --design-values{' ' + source['file'] if source.get('file') else ''}"
    return "the nominal design"


def _check_inputs(study, args: argparse.Namespace) -> None:  # noqa: ANN001
    """--metric and the study's scatter, before anything is computed."""
    from solver.robust import RobustEvaluator
    from solver.sensitivity import DesignError, scatter_factors, select_metrics

    try:
        select_metrics(RobustEvaluator(study), args.metric)
    except DesignError as exc:
        raise CliError([f"--metric: {line}" for line in exc.errors]) from None
    if not scatter_factors(study):
        raise CliError([f"{args.study}: uncertainty: the study has no scatter (no parameters, no point masses)"])


def _write(flag: str, path: Path, text: str) -> None:
    from solver.outputs import atomic_write

    try:
        atomic_write(path, text)
    except OSError as exc:
        raise CliError([f"{flag}: could not write {path} ({exc.strerror or exc})"]) from None


def _num(value: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3f}"


# -- sensitivity -------------------------------------------------------------------------------
def sensitivity_text(result, level: str, top: int, csv_path: str | None) -> str:  # noqa: ANN001
    """The ranked table per metric (largest ST first) of a SensitivityResult."""
    from solver.sensitivity import ranked

    run = result.run
    conf = f"{100 * run.conf_level:g} %"
    lines = [
        f"Sensitivity of {_describe(result.design_source)} of {result.study!r}",
        f"{run.base_samples:,} base samples, {run.evaluated:,} systems evaluated ({run.failed:,} failed), "
        f"{result.elapsed_s:.1f} s",
        f"per {level}: ST total index, S1 first-order index, ± half-width of the {conf} bootstrap interval",
    ]
    for k, metric in enumerate(result.metrics):
        lines.append("")
        head = f"{metric} [{result.units[k]}]: mean {run.mean[k]:.4g}, std {run.std[k]:.4g}"
        lines.append(f"{head} ({int(run.used[k]):,} base samples used)")
        if run.constant[k]:
            lines.append("  constant over the samples: no variance to share out")
            continue
        rows = ranked(result, level, k)
        width = max(len(level), *(len(r[0]) for r in rows[:top]))
        lines.append(f"  {'#':>3}  {level:<{width}}  {'ST':>7} {'±':>6}  {'S1':>7} {'±':>6}")
        for i, (name, st, st_c, s1, s1_c) in enumerate(rows[:top], 1):
            lines.append(f"  {i:>3}  {name:<{width}}  {_num(st):>7} {_num(st_c):>6}  {_num(s1):>7} {_num(s1_c):>6}")
        if len(rows) > top:
            where = f" in {csv_path}" if csv_path else ""
            lines.append(f"  ({len(rows) - top} more{where})")
    return "\n".join(lines) + "\n"


def cmd_sensitivity(args: argparse.Namespace) -> int:
    from solver.sensitivity import (
        MAX_SYSTEMS,
        check_base_samples,
        design_sensitivity,
        level_groups,
        saltelli_rows,
        scatter_factors,
    )

    try:
        check_base_samples(args.samples)
    except ValueError as exc:
        raise CliError([f"--samples: {exc}"]) from None
    study = load_study(args.study)
    _check_inputs(study, args)
    factors = scatter_factors(study)
    rows = saltelli_rows(len(factors), level_groups(factors), args.samples)
    if rows > MAX_SYSTEMS:
        raise CliError(
            [f"--samples: {args.samples:,} base samples need {rows:,} systems here; the limit is {MAX_SYSTEMS:,}"]
        )
    x, source = resolve_design(study, args)
    out = output_dir("--out", args.out)
    result = design_sensitivity(
        study,
        x,
        base_samples=args.samples,
        seed=args.seed,
        resamples=args.resamples,
        metrics=args.metric,
        design_source=source,
    )
    _write("--out", out / "sensitivity.json", json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n")
    buf = io.StringIO()
    csv.writer(buf).writerows(result.csv_rows())
    _write("--out", out / "sensitivity.csv", buf.getvalue())
    if not args.quiet:
        sys.stdout.write(sensitivity_text(result, args.level, args.top, str(out / "sensitivity.csv")))
        print(f"\nwrote {out / 'sensitivity.json'}, {out / 'sensitivity.csv'}")
    return 0


# -- what-if -----------------------------------------------------------------------------------
def _interval(triple: tuple[float, float, float], signed: bool = False) -> str:
    value, low, high = triple
    if not math.isfinite(value):
        return "-"
    fmt = "{:+.4g}" if signed else "{:.4g}"
    return f"{fmt.format(value)} [{fmt.format(low)}, {fmt.format(high)}]"


def what_if_text(result) -> str:  # noqa: ANN001 - a WhatIfResult
    """The before/after table of a WhatIfResult."""
    scaled = ", ".join(f"{p} × {s:g}" for p, s in result.scales)
    conf = f"{100 * result.conf_level:g} %"
    lines = [
        f"What-if of {_describe(result.design_source)} of {result.study!r}: {scaled} "
        f"({len(result.scaled_parameters)} parameters scaled)",
        f"{result.samples:,} {result.sampling} samples, the same draws before and after (common random "
        f"numbers); [{conf} bootstrap interval]; {result.elapsed_s:.1f} s",
        "",
    ]
    cells = []
    for k, metric in enumerate(result.metrics):
        name = f"{metric} [{result.units[k]}]"
        for label, stat in (("MEAN", result.mean[k]), ("STDV", result.std[k])):
            change = _interval(stat.change, signed=True)
            before = stat.before[0]
            if math.isfinite(before) and before != 0 and math.isfinite(stat.change[0]):
                change += f" ({100 * stat.change[0] / abs(before):+.1f} %)"
            cells.append((name, label, _interval(stat.before), _interval(stat.after), change))
            name = ""
    widths = [max(len(c[i]) for c in cells + [("metric", "stat", "before", "after", "change")]) for i in range(5)]
    header = ("metric", "stat", "before", "after", "change")
    lines.append("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
    for c in cells:
        lines.append("  ".join(v.ljust(w) for v, w in zip(c, widths)).rstrip())
    short = [f"{m}: {u:,}" for m, u in zip(result.metrics, result.used) if u < result.samples]
    if short:
        lines.append(f"samples left out (failed before or after): {', '.join(short)} used of {result.samples:,}")
    return "\n".join(lines) + "\n"


def cmd_what_if(args: argparse.Namespace) -> int:
    from solver.sensitivity import DesignError, scatter_factors
    from solver.what_if import scale_vector, what_if

    if args.samples > WHAT_IF_MAX_SAMPLES:
        raise CliError([f"--samples: at most {WHAT_IF_MAX_SAMPLES:,} (got {args.samples:,})"])
    study = load_study(args.study)
    _check_inputs(study, args)
    try:
        scale_vector(scatter_factors(study), args.scale)
    except DesignError as exc:
        raise CliError([f"--scale: {line}" for line in exc.errors]) from None
    x, source = resolve_design(study, args)
    out = output_dir("--out", args.out) if args.out else None
    result = what_if(
        study,
        args.scale,
        x,
        samples=args.samples,
        seed=args.seed,
        resamples=args.resamples,
        metrics=args.metric,
        design_source=source,
    )
    if out is not None:
        _write("--out", out / "what-if.json", json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n")
    if not args.quiet:
        sys.stdout.write(what_if_text(result))
        if out is not None:
            print(f"\nwrote {out / 'what-if.json'}")
    return 0


# -- the parsers -------------------------------------------------------------------------------
def _design_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", help="mountopt.study/1 JSON file")
    p.add_argument(
        "--design",
        type=design_choice,
        default="nominal",
        help="'nominal' (the study system's own design, default) or K: design K of --run's Pareto front",
    )
    p.add_argument("--run", metavar="DIR", help="a `mountopt study run` --out directory (its pareto.json)")
    p.add_argument(
        "--design-values",
        metavar="JSON",
        help="design-variable values as a JSON object {path: number}, @FILE or a FILE name (a pareto.json "
        "entry's x works too); variables left out stay nominal",
    )
    p.add_argument("--metric", action="append", metavar="LABEL", help="only this metric (repeatable), e.g. bounce_hz")
    p.add_argument("--seed", type=non_negative_int, default=None, help="random seed (default: algorithm.seed)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")


def register(subparsers) -> None:
    """Add ``sensitivity`` and ``what-if`` to the mountopt sub-command parsers."""
    sen = subparsers.add_parser(
        "sensitivity", help="Sobol' indices of a design's metrics with respect to the study's tolerances"
    )
    _design_flags(sen)
    sen.add_argument(
        "--samples",
        type=positive_int,
        default=SENSITIVITY_SAMPLES,
        help=f"base samples N, a power of 2 ({SENSITIVITY_SAMPLES}); N·(factors + 2) systems per level",
    )
    sen.add_argument(
        "--resamples",
        type=_at_least(10),
        default=SENSITIVITY_RESAMPLES,
        help=f"bootstrap resamples ({SENSITIVITY_RESAMPLES})",
    )
    sen.add_argument("--level", choices=PRINTED_LEVELS, default="group", help="the level of the printed table (group)")
    sen.add_argument("--top", type=positive_int, default=10, help="rows printed per metric (10); all are in the files")
    sen.add_argument("--out", required=True, help="output directory (sensitivity.json, sensitivity.csv)")
    sen.set_defaults(func=cmd_sensitivity)

    wif = subparsers.add_parser("what-if", help="a design's MEAN and STDV with chosen tolerances scaled")
    _design_flags(wif)
    wif.add_argument(
        "--scale",
        type=scale_item,
        action="append",
        required=True,
        metavar="PATTERN=SCALE",
        help="scale the tolerance of the parameters PATTERN names (a parameter, a group such as mounts.LHM.k0, "
        "an uncertainty.parameters glob, point_masses.BODY[.mass|.position]); 0 switches it off; repeatable, "
        "a later one overrides",
    )
    wif.add_argument(
        "--samples",
        type=_at_least(2),
        default=WHAT_IF_SAMPLES,
        help=f"samples, drawn by the study's uncertainty.sampling ({WHAT_IF_SAMPLES})",
    )
    wif.add_argument(
        "--resamples", type=_at_least(10), default=WHAT_IF_RESAMPLES, help=f"bootstrap resamples ({WHAT_IF_RESAMPLES})"
    )
    wif.add_argument("--out", help="output directory for what-if.json (optional)")
    wif.set_defaults(func=cmd_what_if)
